// The RTL units on their own, under Verilator (issue 18): bt_core against
// the C++ reference at every trail width from 1 to 64, and the hash lookup
// pipeline against the C++ lookup (sim/core/hash_view.h) on every key of a
// shared scene and of a procedural one, one lookup a cycle, with
// back-pressure. Built only where Verilator is; elsewhere one test says so.
#include <gtest/gtest.h>

#if TRAILSIM_HAVE_RTL

#include <fmt/format.h>

#include <deque>
#include <memory>
#include <random>
#include <span>
#include <vector>

#include "Vbt_core_widths.h"
#include "Vhash_unit.h"
#include "core/platform.h"
#include "test_util.h"
#include "verilated.h"

namespace ts::test {
namespace {

uint64_t mask_of(uint32_t w) { return w >= 64 ? ~0ull : ((1ull << w) - 1); }

template <std::size_t N>
uint64_t get_bits(const VlWide<N>& v, unsigned lsb, unsigned width) {
  uint64_t r = 0;
  for (unsigned b = 0; b < width; ++b) r |= static_cast<uint64_t>((v[(lsb + b) / 32] >> ((lsb + b) % 32)) & 1u) << b;
  return r;
}

// The backtrack step as the unit model computes it (FunctionalCheck::
// backtrack_or_end, core/traverse.h), in registers of tw trail and kw key bits.
struct BtRef {
  bool empty;
  uint32_t n;
  uint64_t trail, key;
  uint32_t src;
  bool post_hit;
};
BtRef bt_reference(uint32_t tw, uint32_t kw, uint64_t trail, uint64_t key, bool post_valid, uint64_t post_key,
                   uint64_t pad_key, bool use_post, bool use_uncle, bool use_gu) {
  BtRef r{};
  trail &= mask_of(tw);
  key &= mask_of(kw);
  post_key &= mask_of(kw);
  pad_key &= mask_of(kw);
  r.empty = trail == 0;
  if (r.empty) return r;
  r.n = ctz64(trail);
  r.trail = ((trail >> r.n) ^ 1u) & mask_of(tw);
  r.key = ((key >> r.n) ^ 1u) & mask_of(kw);
  r.post_hit = post_valid && post_key == r.key;
  if (use_post && r.post_hit) r.src = 0;
  else if (use_uncle && r.key == ((pad_key ^ 1u) & mask_of(kw))) r.src = 1;
  else if (use_gu && r.key == (((pad_key >> 1) ^ 1u) & mask_of(kw))) r.src = 2;
  else r.src = 3;
  return r;
}

TEST(RtlVerilog, BacktrackCoreMatchesTheReferenceAtEveryWidth) {
  VerilatedContext vctx;
  Vbt_core_widths m(&vctx, "widths");
  std::mt19937_64 rng(18);
  uint64_t checked = 0, hits[4] = {};
  for (int it = 0; it < 20000; ++it) {
    // Trails with every count of trailing zeros; targets that the registers
    // hold about a third of the time each.
    const uint32_t tz = static_cast<uint32_t>(rng() % 64);
    const uint64_t trail = (rng() | 1u) << tz;
    const uint64_t key = rng() >> (rng() % 64);
    const uint64_t expect = (key >> tz) ^ 1u;
    const bool post_valid = rng() & 1;
    const uint64_t post_key = (rng() % 3 == 0) ? expect : rng();
    const uint64_t pad_key = (rng() % 3 == 0) ? (expect ^ 1u) : (rng() % 2 ? ((expect ^ 1u) << 1) | (rng() & 1) : rng());
    const bool use_post = rng() % 4 != 0, use_uncle = rng() % 4 != 0, use_gu = rng() % 4 != 0;
    m.trail = trail;
    m.key = key;
    m.post_valid = post_valid;
    m.post_key = post_key;
    m.pad_key = pad_key;
    m.use_post = use_post;
    m.use_uncle = use_uncle;
    m.use_gu = use_gu;
    m.eval();
    for (uint32_t w = 1; w <= 64; ++w) {
      for (int g = 0; g < 2; ++g) {
        const uint32_t kw = g == 0 ? w : (w < 64 ? w + 1 : 64);
        const BtRef r = bt_reference(w, kw, trail, key, post_valid, post_key, pad_key, use_post, use_uncle, use_gu);
        const auto& o_trail = g == 0 ? m.a_trail : m.b_trail;
        const auto& o_key = g == 0 ? m.a_key : m.b_key;
        const auto& o_n = g == 0 ? m.a_n : m.b_n;
        const auto& o_src = g == 0 ? m.a_src : m.b_src;
        const uint64_t o_empty = g == 0 ? m.a_empty : m.b_empty;
        const uint64_t o_post_hit = g == 0 ? m.a_post_hit : m.b_post_hit;
        SCOPED_TRACE(fmt::format("trail bits {}, key bits {}, trail {:#x}, key {:#x}, post {} {:#x}, pad {:#x}", w, kw,
                                 trail, key, post_valid, post_key, pad_key));
        ASSERT_EQ(((o_empty >> (w - 1)) & 1) != 0, r.empty);
        if (r.empty) continue;
        ASSERT_EQ(get_bits(o_n, 8 * (w - 1), 8), r.n);
        ASSERT_EQ(get_bits(o_trail, 64 * (w - 1), 64), r.trail);
        ASSERT_EQ(get_bits(o_key, 64 * (w - 1), 64), r.key);
        ASSERT_EQ(((o_post_hit >> (w - 1)) & 1) != 0, r.post_hit);
        ASSERT_EQ(get_bits(o_src, 2 * (w - 1), 2), r.src);
        ++checked;
        ++hits[r.src];
      }
    }
  }
  // Every source was exercised, at every width.
  EXPECT_GT(checked, 1000000u);
  for (uint64_t h : hits) EXPECT_GT(h, 10000u);
}

// A test bench for hash_unit (the build the co-simulation uses): keys enter
// as its 256 slots free up, D and T reads are answered after fixed
// latencies from the tables, the memory refuses requests at random with
// probability `refuse`, and the output refuses `stall_out` cycles of every 64.
class HashBench {
 public:
  static constexpr uint32_t kSlots = 256;
  struct Options {
    uint32_t d_latency = 5, t_latency = 5, interval = 1, stall_out = 0;
    double refuse = 0;
  };
  HashBench(const PerfectHash& h, const Options& o) : h_(h), v_(h.view()), o_(o), m_(&vctx_, "hash") {
    m_.cfg_seed = v_.coeffs.seed;
    m_.cfg_a = v_.coeffs.a;
    m_.cfg_c = v_.coeffs.c;
    m_.cfg_d_size = v_.d_size;
    m_.cfg_t_size = v_.t_size;
    m_.cfg_t_m1 = v_.t_size - 1;
    m_.cfg_d1_bits = v_.d1_bits;
    m_.cfg_d_base = 0x1000;
    m_.cfg_d_bytes = 4;
    m_.cfg_t_base = 0x100000000ull;
    m_.cfg_interval = o.interval;
    m_.rst = 1;
    m_.clk = 0;
    m_.eval();
    m_.clk = 1;
    m_.eval();
    m_.clk = 0;
    m_.rst = 0;
  }

  struct Stats {
    uint64_t cycles = 0, accepted = 0, done = 0;
    uint64_t refused_in = 0;  ///< cycles a key was offered, a slot free, and in_ready low
    uint64_t bubbles = 0;     ///< steady-state cycles the output could leave but had nothing
  };

  // Looks every key up; checks each D index, T index and address, and the
  // node found, against the C++ lookup.
  Stats run(std::span<const uint64_t> keys) {
    Stats st;
    const bool failed_before = ::testing::Test::HasFailure();
    std::deque<uint16_t> free;
    for (uint32_t s = 0; s < kSlots; ++s) free.push_back(static_cast<uint16_t>(s));
    std::size_t next = 0;
    std::mt19937 rng(7);
    std::bernoulli_distribution no(o_.refuse);
    std::vector<uint64_t> key_of(kSlots);
    struct Reply {
      uint64_t ready;
      uint16_t slot;
      uint32_t data;
    };
    std::deque<Reply> d_fly, t_fly;
    auto expect = [&](uint16_t s, uint32_t* di, uint32_t* ti) { return hash_lookup(v_, key_of[s], di, ti); };
    while (st.done < keys.size()) {
      const uint64_t c = st.cycles++;
      if (c > 100 * keys.size() + 1000) {
        ADD_FAILURE() << "the pipeline stopped: " << st.done << " of " << keys.size() << " lookups done";
        return st;
      }
      // One reply per table a cycle, the oldest due.
      auto reply = [c](std::deque<Reply>& q, auto& valid, auto& slot, auto& data) {
        valid = !q.empty() && q.front().ready <= c;
        slot = valid ? q.front().slot : 0;
        data = valid ? q.front().data : 0;
        if (valid) q.pop_front();
      };
      reply(t_fly, m_.tresp_valid, m_.tresp_slot, m_.tresp_data);
      reply(d_fly, m_.dresp_valid, m_.dresp_slot, m_.dresp_data);
      const bool feed = next < keys.size() && !free.empty();
      m_.en = 1;
      m_.in_valid = feed;
      m_.in_slot = feed ? free.front() : 0;
      m_.in_key = feed ? keys[next] : 0;
      m_.eval();
      const bool out_ok = !(o_.stall_out && c % 64 < o_.stall_out);
      m_.tr_ready = m_.tr_valid && !no(rng);
      m_.dr_ready = m_.dr_valid && !no(rng);
      m_.out_ready = m_.out_valid && out_ok;
      if (m_.tr_ready) {
        const uint16_t s = static_cast<uint16_t>(m_.tr_slot);
        uint32_t di, ti;
        expect(s, &di, &ti);
        EXPECT_EQ(m_.tr_index, ti) << "key " << key_of[s];
        EXPECT_EQ(m_.tr_addr, 0x100000000ull + 4ull * ti);
        t_fly.push_back({c + o_.t_latency, s, static_cast<uint32_t>(h_.t[m_.tr_index % h_.t.size()])});
      }
      if (m_.dr_ready) {
        const uint16_t s = static_cast<uint16_t>(m_.dr_slot);
        uint32_t di, ti;
        expect(s, &di, &ti);
        EXPECT_EQ(m_.dr_index, di) << "key " << key_of[s];
        EXPECT_EQ(m_.dr_addr, 0x1000ull + 4ull * di);
        d_fly.push_back({c + o_.d_latency, s, h_.d[m_.dr_index % h_.d.size()]});
      }
      // In the steady state of a stalling output (past the first windows,
      // before the last 256 lookups), the done FIFO is never empty when the
      // output may take one.
      if (o_.stall_out && out_ok && c > 1024 && st.done + kSlots < keys.size() && !m_.out_valid) ++st.bubbles;
      if (m_.out_ready) {
        const uint16_t s = static_cast<uint16_t>(m_.out_slot);
        uint32_t di, ti;
        EXPECT_EQ(static_cast<NodeRef>(m_.out_ref), expect(s, &di, &ti)) << "key " << key_of[s];
        free.push_back(s);
        ++st.done;
      }
      if (feed && m_.in_ready) {
        key_of[free.front()] = keys[next++];
        free.pop_front();
        ++st.accepted;
      } else if (feed) {
        ++st.refused_in;
      }
      m_.clk = 1;
      m_.eval();
      m_.clk = 0;
      if (!failed_before && ::testing::Test::HasFailure()) return st;  // one difference is enough
    }
    return st;
  }

 private:
  const PerfectHash& h_;
  HashView v_;
  Options o_;
  VerilatedContext vctx_;
  Vhash_unit m_;
};

std::vector<uint64_t> all_keys(const Bvh& b) {
  std::vector<uint64_t> k(b.node_keys.begin(), b.node_keys.end());
  k.insert(k.end(), b.leaf_keys.begin(), b.leaf_keys.end());
  return k;
}

TEST(RtlVerilog, HashPipelineFindsEveryKeyOfASharedScene) {
  TS_REQUIRE_SHARED_SCENES();
  const Built& b = built(shared_scene("conference.glb"));
  const std::vector<uint64_t> keys = all_keys(b.bvh);
  HashBench::Options o;
  o.d_latency = 6;
  o.t_latency = 9;
  o.refuse = 0.25;
  const HashBench::Stats st = HashBench(b.hash, o).run(keys);
  EXPECT_EQ(st.done, keys.size());
}

TEST(RtlVerilog, HashPipelineFindsEveryKeyOfAProceduralScene) {
  const Built& b = built("default");
  const std::vector<uint64_t> keys = all_keys(b.bvh);
  HashBench::Options o;
  o.d_latency = 3;
  o.t_latency = 2;
  o.refuse = 0.25;
  const HashBench::Stats st = HashBench(b.hash, o).run(keys);
  EXPECT_EQ(st.done, keys.size());
}

TEST(RtlVerilog, HashPipelineTakesOneLookupPerCycleAndHoldsUnderBackPressure) {
  const Built& b = built("grid:n=32");
  const std::vector<uint64_t> keys = all_keys(b.bvh);
  ASSERT_GT(keys.size(), 2000u);
  const uint64_t n = keys.size();
  HashBench::Options o;
  {
    // Memory always takes and the output always drains: a lookup enters in
    // every cycle, and the last leaves hash.latency (4) + D + T latency
    // cycles after it entered.
    const HashBench::Stats st = HashBench(b.hash, o).run(keys);
    EXPECT_EQ(st.done, n);
    EXPECT_EQ(st.refused_in, 0u);
    EXPECT_EQ(st.cycles, n + 4 + 5 + 5);
  }
  {
    // hash.issue_interval 2: one every other cycle.
    o.interval = 2;
    const HashBench::Stats st = HashBench(b.hash, o).run(keys);
    EXPECT_EQ(st.done, n);
    EXPECT_EQ(st.cycles, 2 * (n - 1) + 1 + 4 + 5 + 5);
    o.interval = 1;
  }
  {
    // The output refuses 48 cycles of every 64: the 256 slots fill and keys
    // wait for them. Every lookup still comes out once and right, the input
    // never refuses a key it has room for, and in the steady state the
    // output leaves in every cycle it may: 16 a window, so 4 cycles a lookup.
    o.stall_out = 48;
    const HashBench::Stats st = HashBench(b.hash, o).run(keys);
    EXPECT_EQ(st.done, n);
    EXPECT_EQ(st.refused_in, 0u);
    EXPECT_EQ(st.bubbles, 0u);
    EXPECT_GE(st.cycles, 4 * n - 64);
    EXPECT_LE(st.cycles, 4 * n + 256);
  }
  {
    // And with the memory refusing a quarter of the requests as well.
    o.refuse = 0.25;
    const HashBench::Stats st = HashBench(b.hash, o).run(keys);
    EXPECT_EQ(st.done, n);
    EXPECT_EQ(st.refused_in, 0u);
  }
}

}  // namespace
}  // namespace ts::test

#else

TEST(RtlVerilog, SkippedWithoutVerilator) {
  GTEST_SKIP() << "skipped: this build has no Verilator (the RTL units are not built; scripts/deps.sh installs it)";
}

#endif
