// The unit model's parts on their own: the registered queue, the timing
// wheel, the cache's LRU, and the memory system's timing (each checked
// against numbers worked out by hand).
#include <gtest/gtest.h>

#include <random>

#include "rtl_model/common/queue.h"
#include "rtl_model/config/config.h"
#include "rtl_model/memory/impl/cache.h"
#include "rtl_model/memory/impl/memory_system.h"
#include "rtl_model/stats/stat_set.h"

namespace ts::rtl::test {
namespace {

TEST(RtlParts, QueueHandOffsAreRegistered) {
  Queue<int> q;
  uint64_t consumer = kNever, producer = kNever;
  q.init(2);
  q.set_consumer_wake(&consumer);
  q.add_producer_wake(&producer);
  ASSERT_TRUE(q.can_push(10));
  q.push(1, 10);
  EXPECT_EQ(consumer, 11u);        // the consumer may take it next cycle
  EXPECT_FALSE(q.can_pop(10));     // not in the cycle it was pushed
  EXPECT_TRUE(q.can_pop(11));
  q.push(2, 10);
  EXPECT_FALSE(q.can_push(10));    // full
  EXPECT_EQ(q.pop(11), 1);
  EXPECT_EQ(producer, 12u);        // a pop from a full queue wakes the producers
  EXPECT_FALSE(q.can_push(11));    // room freed in cycle 11 is offered from 12
  EXPECT_TRUE(q.can_push(12));
  producer = kNever;
  EXPECT_EQ(q.pop(12), 2);
  EXPECT_EQ(producer, kNever);     // it was not full: no producer can have been refused
}

TEST(RtlParts, TimingWheelGivesTheOrderOfATimedHeap) {
  // Without a lane, and with one whose latency a third of the entries have
  // (so lane and wheel entries fall due in the same cycles): the same order.
  for (const uint64_t lane : {uint64_t{0}, uint64_t{4}}) {
    std::mt19937 rng(11);
    TimingWheel<uint32_t> wheel;
    if (lane) wheel.set_lane(lane);
    TimedHeap<uint32_t> heap;
    uint64_t now = 0;
    uint32_t id = 0;
    for (int step = 0; step < 20000; ++step) {
      // Add a few entries: some far beyond the wheel, some a lane's latency
      // ahead, some due within a few cycles of those (ties with the lane),
      // some anywhere in the wheel.
      const int adds = static_cast<int>(rng() % 3);
      for (int k = 0; k < adds; ++k) {
        const uint32_t pick = rng() % 30;
        const uint64_t d = pick < 3 ? 500 + rng() % 5000 : pick < 12 ? 4 : pick < 21 ? 1 + rng() % 12 : 1 + rng() % 300;
        wheel.push(now + d, id, now);
        heap.push(now + d, id);
        ++id;
      }
      ASSERT_EQ(wheel.top_ready(), heap.top_ready());
      if (!heap.empty()) {
        uint64_t ready = 0;
        ASSERT_EQ(wheel.top(&ready), heap.top());
        ASSERT_EQ(ready, heap.top_ready());
      }
      // Move on by a cycle or to the next due one (every other step), and
      // take out everything due then.
      if (!heap.empty()) now = (step & 1) ? heap.top_ready() : std::min(now + 1, heap.top_ready());
      while (!heap.empty() && heap.top_ready() <= now) {
        ASSERT_EQ(wheel.top_ready(), heap.top_ready());
        ASSERT_EQ(wheel.pop(), heap.pop());
      }
      ASSERT_EQ(wheel.size(), heap.size());
    }
  }
}

TEST(RtlParts, CacheReplacesTheLeastRecentlyUsedLine) {
  Cache c;
  c.init(2 * 64, 2, 64);  // one set of two ways
  auto access = [&c](uint64_t line) {
    uint32_t s = c.find(line);
    const bool hit = s != Cache::kMiss;
    if (!hit) {
      s = c.victim(line);
      c.install(s, line);
    }
    c.touch(s);
    return hit;
  };
  EXPECT_FALSE(access(1));
  EXPECT_FALSE(access(2));
  EXPECT_TRUE(access(1));   // 2 is now the least recently used
  EXPECT_FALSE(access(3));  // evicts 2
  EXPECT_TRUE(access(1));
  EXPECT_FALSE(access(2));  // evicts 3
  EXPECT_FALSE(access(3));
}

Config mem_config() {
  return Config::from_json({{"memory", {{"latency", 100}, {"bytes_per_cycle", 16}, {"max_outstanding", 2}}},
                            {"cache", {{"nodes", {{"hit_latency", 3}, {"size_kib", 1}, {"ways", 2}}},
                                       {"stack", {{"hit_latency", 2}, {"size_kib", 1}, {"ways", 1}}}}}});
}

MemRequest node_read(uint64_t addr) {
  MemRequest r;
  r.addr = addr;
  r.bytes = 64;
  r.table = Table::Nodes;
  return r;
}

TEST(RtlParts, MemoryTimingMatchesTheHandCount) {
  MemorySystem m(mem_config());
  // A miss: found after the hit latency (3), memory latency 100, then a
  // 64-byte line at 16 bytes a cycle (4): 10 + 3 + 100 + 4 = 117.
  MemReply a = m.access(node_read(0), 10);
  ASSERT_TRUE(a.taken());
  EXPECT_EQ(a.ready, 117u);
  // The port serves one access a cycle.
  EXPECT_EQ(m.access(node_read(64), 10).refused, MemRefusal::Port);
  EXPECT_EQ(m.retry_cycle(MemRefusal::Port, 10), 11u);
  // A second miss one cycle later queues behind the first on the channel:
  // its data could start at 11 + 103 = 114 but the channel is busy until 117.
  MemReply b = m.access(node_read(64), 11);
  EXPECT_EQ(b.ready, 121u);
  // Two misses in flight is memory.max_outstanding: a third waits for the first.
  MemReply c = m.access(node_read(128), 12);
  EXPECT_EQ(c.refused, MemRefusal::Full);
  EXPECT_EQ(m.retry_cycle(MemRefusal::Full, 12), 117u);
  // A hit on a line still on its way waits for it (a pending hit) ...
  MemReply d = m.access(node_read(0), 13);
  EXPECT_EQ(d.ready, 117u);
  // ... and once it is there, a hit takes the hit latency.
  MemReply e = m.access(node_read(0), 200);
  EXPECT_EQ(e.ready, 203u);
  const auto& s = m.table_stats(Table::Nodes);
  EXPECT_EQ(s.misses, 2u);
  EXPECT_EQ(s.pending_hits, 1u);
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.memory_bytes, 128u);
  EXPECT_EQ(s.requests, 4u);
}

TEST(RtlParts, StackSpillsAreWrittenBackOnlyWhenEvicted) {
  MemorySystem m(mem_config());
  MemRequest w;
  w.addr = 0;
  w.bytes = 4;
  w.table = Table::Stack;
  w.write = true;
  // A write allocates without a fetch: no memory traffic, ready at the hit latency.
  EXPECT_EQ(m.access(w, 5).ready, 7u);
  MemRequest r = w;
  r.write = false;
  EXPECT_EQ(m.access(r, 6).ready, 8u);  // read back: a hit
  EXPECT_EQ(m.table_stats(Table::Stack).memory_bytes, 0u);
  // A write to a line mapping to the same set (1 KiB, direct mapped) evicts the dirty line.
  w.addr = 1024;
  m.access(w, 7);
  StatSet st;
  m.report(st);
  EXPECT_EQ(st.find("memory.channel.writeback_bytes")->u, 64u);
}

}  // namespace
}  // namespace ts::rtl::test
