// Fuzz target: the unit model's configuration parser must refuse every bad
// file (not JSON, unknown keys, wrong types, out-of-range values) with a
// UserError, never crash.
#include <cstdint>

#include "core/error.h"
#include "fuzz_util.h"
#include "rtl_model/config/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ts::fuzz::TempFile f(data, size, ".json");
  try {
    ts::rtl::Config::from_file(f.path());
  } catch (const ts::UserError&) {
  }
  return 0;
}
