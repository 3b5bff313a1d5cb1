#pragma once
// Shared by the fuzz targets: the input written to a temporary file, since
// the readers under test take paths (as trailsim's commands do).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace ts::fuzz {

class TempFile {
 public:
  TempFile(const uint8_t* data, size_t size, const char* suffix) {
    path_ = std::string("/tmp/trailsim_fuzz_") + std::to_string(::getpid()) + suffix;
    if (FILE* f = std::fopen(path_.c_str(), "wb")) {
      if (size) std::fwrite(data, 1, size, f);
      std::fclose(f);
    }
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace ts::fuzz
