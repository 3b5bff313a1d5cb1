#pragma once
// Comparing one ray of two captures (GPU against host): the ray, its result
// and its event stream must be the same bit for bit; the SM id and the clock
// readings, which only a GPU capture has, are ignored. Used by the trace
// comparison tool, the GPU bench and the tests.
#include <fmt/format.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>

#include "traces/event.h"
#include "traces/trace.h"

namespace ts::cuda {

inline bool same_bits(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

inline bool same_event(const Event& a, const Event& b) {
  return a.kind == b.kind && a.a == b.a && a.b == b.b && a.ref == b.ref && a.u64 == b.u64;
}

inline std::string event_text(const Event& e) {
  return fmt::format("{{kind {} a {} b {} ref {} u64 {:#x}}}", e.kind, e.a, e.b, e.ref, e.u64);
}

/// Empty when ray `a` (events `ea`) and ray `b` (events `eb`) agree in every
/// field but sm, clock_start and clock_end; else the first difference in words.
inline std::string compare_ray(const RayRecord& a, std::span<const Event> ea, const RayRecord& b,
                               std::span<const Event> eb) {
  if (!same_bits(&a.ray, &b.ray, sizeof(Ray))) return "the rays differ";
  if (!same_bits(&a.t, &b.t, sizeof(float)) || !same_bits(&a.u, &b.u, sizeof(float)) ||
      !same_bits(&a.v, &b.v, sizeof(float)) || a.prim != b.prim)
    return fmt::format("results differ: prim {} t {} u {} v {} against prim {} t {} u {} v {}", a.prim, a.t, a.u, a.v,
                       b.prim, b.t, b.u, b.v);
  if (a.status != b.status) return fmt::format("status {} against {}", a.status, b.status);
  if (a.pixel != b.pixel) return fmt::format("pixel {} against {}", a.pixel, b.pixel);
  if (a.event_count != b.event_count || ea.size() != eb.size())
    return fmt::format("{} events against {}", ea.size(), eb.size());
  for (std::size_t e = 0; e < ea.size(); ++e)
    if (!same_event(ea[e], eb[e]))
      return fmt::format("event {} differs: {} against {}", e, event_text(ea[e]), event_text(eb[e]));
  return {};
}

}  // namespace ts::cuda
