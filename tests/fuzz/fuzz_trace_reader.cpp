// Fuzz target: the trace reader must refuse every malformed file with a
// UserError (naming the offset), never crash, hang or over-allocate.
#include <cstdint>
#include <vector>

#include "core/error.h"
#include "fuzz_util.h"
#include "traces/trace.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ts::fuzz::TempFile f(data, size, ".trace");
  try {
    ts::TraceReader r(f.path());
    // The records alone first (they read without the checksum, so they
    // must refuse bad bytes by themselves), then every chunk whole.
    std::vector<ts::RayRecord> recs;
    try {
      for (std::size_t i = 0; i < r.chunk_count(); ++i) r.read_chunk_rays(i, recs);
    } catch (const ts::UserError&) {
    }
    ts::TraceChunk c;
    for (std::size_t i = 0; i < r.chunk_count(); ++i) r.read_chunk(i, c);
  } catch (const ts::UserError&) {
  }
  return 0;
}
