#pragma once
// The host side of a GPU capture that does not depend on CUDA: rays are
// recorded in passes with a bounded event buffer per ray; rays that overflow
// it are recorded again with a bigger one (up to a limit, beyond which the
// capture fails with the counts a user can act on); the results are handed
// on in ray order, one block at a time. The CUDA backend (cuda_capture.cpp)
// and the host backend of the tests implement RecordBackend, so the whole
// pass / retry / packing logic is tested without a GPU. Header-only, so
// that the tests build it where there is no nvcc.
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <span>
#include <vector>

#include "core/error.h"
#include "traces/event.h"
#include "traces/trace.h"

namespace ts::cuda {

/// What one recording pass returns.
struct PassOutput {
  std::vector<RayRecord> recs;    ///< one per id, in id order
  std::vector<uint8_t> overflow;  ///< one per id: 1 when the ray needed more than cap events
  std::vector<Event> events;      ///< events of the rays that fit, packed in id order
  uint32_t overflowed = 0;        ///< rays with overflow set, as the backend counted them
  uint32_t max_count = 0;         ///< largest event_count among the overflowed rays
};

/// Records rays of one batch. Virtual on purpose: a host-only interface.
class RecordBackend {
 public:
  virtual ~RecordBackend() = default;
  /// Most rays one pass may hold with `cap` event slots each (at least 1).
  virtual uint32_t pass_capacity(uint32_t cap) = 0;
  /// Records batch rays `ids` (at most pass_capacity(cap) of them) with room
  /// for `cap` events each. Contract: out.recs[k].event_count is the count ray
  /// ids[k] produced, also when it overflowed; out.events holds, for each
  /// ray that did not overflow, its events, in id order.
  virtual void record(std::span<const uint32_t> ids, uint32_t cap, PassOutput& out) = 0;
};

struct DriverOptions {
  uint32_t initial_events_per_ray = 1024;  ///< slots per ray in the first pass
  uint32_t max_events_per_ray = 1u << 22;  ///< a ray needing more fails the capture
};

struct DriverStats {
  uint32_t passes = 0;
  uint64_t overflowed_rays = 0;  ///< rays recorded again with a bigger buffer
  uint32_t max_events = 0;       ///< most events any ray produced
  uint32_t largest_cap = 0;      ///< largest per-ray buffer a pass used
};

/// Receives the rays [first, first + recs.size()) in order: records, their
/// events packed, and offsets (recs.size() + 1 entries, offsets[0] == 0).
using BlockSink = std::function<void(uint64_t first, std::span<const RayRecord> recs, std::span<const Event> events,
                                     std::span<const uint64_t> offsets)>;

/// Offsets of the packed events of a pass: slot k's events start at
/// offsets[k]; an overflowed slot contributes none. n + 1 entries.
inline std::vector<uint64_t> pack_offsets(std::span<const RayRecord> recs, std::span<const uint8_t> overflow) {
  TS_ASSERT(recs.size() == overflow.size(), "one overflow flag per record");
  std::vector<uint64_t> off(recs.size() + 1);
  off[0] = 0;
  for (std::size_t k = 0; k < recs.size(); ++k) off[k + 1] = off[k] + (overflow[k] ? 0 : recs[k].event_count);
  return off;
}

namespace detail {

/// Checks what a backend returned against its contract: the overflow flags
/// agree with the event counts and with the backend's own totals, and the
/// packed events are as many as the rays that fit produced.
inline void check_pass(const PassOutput& p, std::size_t n, uint32_t cap) {
  TS_ASSERT(p.recs.size() == n && p.overflow.size() == n, "a record and a flag per ray of the pass");
  uint32_t over = 0, max_count = 0;
  uint64_t fit_events = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const bool o = p.recs[k].event_count > cap;
    TS_ASSERT(o == (p.overflow[k] != 0), fmt::format("overflow flag of slot {} disagrees with its count {} (cap {})",
                                                     k, p.recs[k].event_count, cap));
    if (o) {
      ++over;
      max_count = std::max(max_count, p.recs[k].event_count);
    } else {
      fit_events += p.recs[k].event_count;
    }
  }
  TS_ASSERT(over == p.overflowed, fmt::format("pass counted {} overflowed rays, flags say {}", p.overflowed, over));
  TS_ASSERT(max_count == p.max_count, fmt::format("pass largest count {}, records say {}", p.max_count, max_count));
  TS_ASSERT(fit_events == p.events.size(),
            fmt::format("{} packed events, records say {}", p.events.size(), fit_events));
}

/// The rays of one block while it is being recorded: each ray's record and
/// where its events are (which pass buffer, at which offset).
struct BlockState {
  std::vector<RayRecord> recs;
  std::vector<uint32_t> buffer;  ///< index into `passes`
  std::vector<uint64_t> at;      ///< offset in that buffer
  std::vector<std::vector<Event>> passes;
};

}  // namespace detail

/// Records rays [0, ray_count) through `backend` and hands them to `sink` in
/// ray order. Throws UserError when a ray needs more than
/// options.max_events_per_ray events, with the number of such rays in the
/// block and the largest count needed.
inline DriverStats run_capture(RecordBackend& backend, uint64_t ray_count, const DriverOptions& opt,
                               const BlockSink& sink) {
  if (ray_count > std::numeric_limits<uint32_t>::max())
    throw UserError(fmt::format("{} rays: a GPU capture takes at most {} rays", ray_count,
                                std::numeric_limits<uint32_t>::max()));
  if (opt.max_events_per_ray == 0) throw UserError("--max-events-per-ray must be at least 1");
  DriverStats st;
  const uint32_t cap0 = std::max<uint32_t>(1, std::min(opt.initial_events_per_ray, opt.max_events_per_ray));
  const uint32_t block = std::max<uint32_t>(1, backend.pass_capacity(cap0));
  const uint32_t n_total = static_cast<uint32_t>(ray_count);
  st.largest_cap = ray_count ? cap0 : 0;
  PassOutput pass;
  std::vector<uint32_t> ids, pending, next;
  for (uint32_t first = 0; first < n_total; first += std::min(block, n_total - first)) {
    const uint32_t n = std::min(block, n_total - first);
    detail::BlockState b;
    b.recs.resize(n);
    b.buffer.assign(n, 0);
    b.at.assign(n, 0);
    pending.resize(n);
    std::iota(pending.begin(), pending.end(), first);
    uint32_t cap = cap0;
    for (int round = 0; !pending.empty(); ++round) {
      // Deterministic traversal: a retry with cap >= the count a ray needed
      // must fit. A second retry means the device and the count disagree.
      TS_ASSERT(round < 3, fmt::format("rays still overflow after {} retries with {} events per ray", round, cap));
      next.clear();
      uint32_t need_max = 0, beyond = 0;
      const uint32_t per_pass = std::max<uint32_t>(1, backend.pass_capacity(cap));
      for (std::size_t p0 = 0; p0 < pending.size(); p0 += per_pass) {
        const std::size_t m = std::min<std::size_t>(per_pass, pending.size() - p0);
        ids.assign(pending.begin() + static_cast<std::ptrdiff_t>(p0),
                   pending.begin() + static_cast<std::ptrdiff_t>(p0 + m));
        pass = PassOutput{};
        backend.record(ids, cap, pass);
        ++st.passes;
        detail::check_pass(pass, m, cap);
        const uint32_t buf = static_cast<uint32_t>(b.passes.size());
        uint64_t off = 0;
        for (std::size_t k = 0; k < m; ++k) {
          const uint32_t local = ids[k] - first;
          const RayRecord& r = pass.recs[k];
          st.max_events = std::max(st.max_events, r.event_count);
          if (pass.overflow[k]) {
            if (round == 0) ++st.overflowed_rays;
            need_max = std::max(need_max, r.event_count);
            if (r.event_count > opt.max_events_per_ray) ++beyond;
            next.push_back(ids[k]);
            continue;
          }
          b.recs[local] = r;
          b.buffer[local] = buf;
          b.at[local] = off;
          off += r.event_count;
        }
        b.passes.push_back(std::move(pass.events));
      }
      if (beyond)
        throw UserError(fmt::format(
            "{} of rays {}..{} need more than --max-events-per-ray {} events (the largest needs {}); the GPU "
            "capture refused them: raise --max-events-per-ray to at least {}",
            beyond, first, first + n - 1, opt.max_events_per_ray, need_max, need_max));
      // Retry with the next power of two that holds the largest count.
      if (!next.empty())
        cap = need_max > (1u << 31) ? need_max : std::min(opt.max_events_per_ray, std::bit_ceil(need_max));
      st.largest_cap = std::max(st.largest_cap, cap);
      pending.swap(next);
    }
    // Assemble the block in ray order.
    std::vector<uint64_t> offsets(n + 1, 0);
    for (uint32_t k = 0; k < n; ++k) offsets[k + 1] = offsets[k] + b.recs[k].event_count;
    std::vector<Event> events(offsets[n]);
    for (uint32_t k = 0; k < n; ++k) {
      const std::vector<Event>& src = b.passes[b.buffer[k]];
      std::copy_n(src.begin() + static_cast<std::ptrdiff_t>(b.at[k]), b.recs[k].event_count,
                  events.begin() + static_cast<std::ptrdiff_t>(offsets[k]));
    }
    sink(first, b.recs, events, offsets);
  }
  return st;
}

}  // namespace ts::cuda
