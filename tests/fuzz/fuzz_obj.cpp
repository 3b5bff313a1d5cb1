// Fuzz target: OBJ loading must refuse malformed input with a UserError,
// never crash.
#include <cstdint>

#include "core/error.h"
#include "fuzz_util.h"
#include "scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ts::fuzz::TempFile f(data, size, ".obj");
  try {
    ts::load_scene(f.path());
  } catch (const ts::UserError&) {
  }
  return 0;
}
