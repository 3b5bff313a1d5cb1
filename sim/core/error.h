#pragma once
// Two kinds of error (STYLE.md item 9): UserError is the user's fault (bad
// scene, trace, config or option) and ends the program with a message and exit
// code 2; TS_PANIC is a bug in trailsim and aborts with what was expected.
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace ts {

class UserError : public std::runtime_error {
 public:
  explicit UserError(const std::string& what) : std::runtime_error(what) {}
};

[[noreturn]] inline void panic(const char* file, int line, const std::string& what) {
  std::fprintf(stderr, "trailsim: internal error (a bug, please report) at %s:%d: %s\n", file, line,
               what.c_str());
  std::abort();
}

}  // namespace ts

#define TS_PANIC(msg) ::ts::panic(__FILE__, __LINE__, (msg))
#define TS_ASSERT(cond, msg)                                            \
  do {                                                                  \
    if (!(cond)) ::ts::panic(__FILE__, __LINE__, std::string(#cond ": ") + (msg)); \
  } while (0)
