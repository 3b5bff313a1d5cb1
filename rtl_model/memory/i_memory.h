#pragma once
// The memory system seen by the units: one cache per table group in front of
// one memory channel. An access is offered at a cycle and is either taken,
// with the cycle its data is ready, or refused (the cache's ports are used
// this cycle, or too many misses are in flight) with nothing changed, so the
// unit retries: a valid/ready hand-off whose reply time is known when it is
// taken.
#include <cstdint>

#include "rtl_model/common/component.h"

namespace ts::rtl {

/// What an access reads or writes; each table is counted on its own.
enum class Table : uint8_t {
  Nodes = 0,  ///< inner nodes, 64 bytes at node_base + ref * 64
  Leaves,     ///< leaf records, 8 bytes at leaf_base + leaf * 8
  Parents,    ///< parent links, 4 bytes (parent method)
  Triangles,  ///< 48 bytes at tri_base + index * 48
  HashD,      ///< displacement table entries
  HashT,      ///< node table entries, 4 bytes
  Stack,      ///< spilled stack entries (stack method)
  kCount
};
inline constexpr int kTableCount = static_cast<int>(Table::kCount);
const char* table_name(Table t);

/// The caches, one per table group.
enum class CacheId : uint8_t { Nodes = 0, Triangles, Hash, Stack, kCount };
inline constexpr int kCacheCount = static_cast<int>(CacheId::kCount);
const char* cache_name(CacheId c);
/// Which cache serves a table: nodes, leaves and parent links share the node cache.
CacheId cache_of(Table t);

struct MemRequest {
  uint64_t addr = 0;
  uint32_t bytes = 0;
  Table table = Table::Nodes;
  bool write = false;  ///< writes are posted: the writer does not wait for them
  uint16_t slot = 0;   ///< the ray slot it is for (for stuck reports)
};

enum class MemRefusal : uint8_t { None = 0, Port, Full };

struct MemReply {
  uint64_t ready = 0;                   ///< cycle the data is there (taken accesses)
  MemRefusal refused = MemRefusal::None;
  bool taken() const { return refused == MemRefusal::None; }
};

class IMemory : public IComponent {
 public:
  /// Offers `r` in cycle `now`. Contract: a refused access changes nothing;
  /// a taken one is ready at a cycle > now (reads) and counts in the stats.
  virtual MemReply access(const MemRequest& r, uint64_t now) = 0;
  /// After a refusal for `why` in cycle `now`: the first cycle a retry can be
  /// taken (now + 1 for a busy port; the next miss completing for Full).
  virtual uint64_t retry_cycle(MemRefusal why, uint64_t now) const = 0;
};

}  // namespace ts::rtl
