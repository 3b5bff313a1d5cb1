#pragma once
// The per-ray bodies of the CUDA kernels, as TS_HD functions: kernels.cu runs
// them one thread per ray, and tests/test_cuda_body.cpp runs the very same
// code on the host (no GPU needed) against the golden host capture. They call
// the one traversal core (core/traverse.h) with the one recorder
// (RecordingHooks, traces/event.h); nothing here re-implements the loop.
//
// Plain C++ with TS_HD: no CUDA types, so g++ compiles it too. The only
// device-only parts are the SM id and clock64() readings of a RayRecord,
// which are 0 on the host (as in the host capture).
#include <cstdint>

#include "core/methods.h"
#include "core/platform.h"
#include "core/traverse.h"
#include "traces/event.h"
#include "traces/trace.h"

namespace ts::cuda {

/// Traversal parameters of one ray, as golden/golden.h trace_one sets them.
TS_HD TS_INLINE TraversalParams ray_params(Method m, uint32_t blocks, bool any_hit) {
  TraversalParams p;
  p.method = m;
  p.blocks = blocks;
  p.any_hit = any_hit;
  return p;
}

/// Where ray `i` starts: its resume point when the hash method runs with
/// block `resume` and the batch has one for it, else the root (nullptr). The
/// same rule as trace_one in golden/golden.h.
TS_HD TS_INLINE const ResumePoint* ray_start(Method m, uint32_t blocks, const ResumePoint* resume,
                                             uint32_t resume_count, uint32_t i) {
  if (m == Method::Hash && (blocks & kBlockResume) != 0 && resume != nullptr && i < resume_count) return &resume[i];
  return nullptr;
}

#if defined(__CUDA_ARCH__)
__device__ __forceinline__ uint32_t sm_id() {
  uint32_t id;
  asm volatile("mov.u32 %0, %%smid;" : "=r"(id));
  return id;
}
#endif

/// Traces one ray with RecordingHooks into `buf` (room for `cap` events) and
/// fills `out` (pixel is left 0 for the caller). Contract: out->event_count is
/// the number of events the ray produced, also when that is more than `cap`;
/// then only the first `cap` are in `buf` and the function returns true
/// (overflow). On the device, out->sm is the SM the thread ran on and
/// clock_start / clock_end are clock64() around the traversal; 0 on the host.
TS_HD TS_INLINE bool capture_one_ray(const SceneView& s, const Ray& ray, const TraversalParams& prm,
                                     const ResumePoint* start, Event* buf, uint32_t cap, RayRecord* out) {
  RecordingHooks h;
  h.out = buf;
  h.capacity = cap;
  h.count = 0;
#if defined(__CUDA_ARCH__)
  const uint64_t c0 = static_cast<uint64_t>(clock64());
#endif
  const Hit hit = traverse(s, ray, prm, h, start);
  RayRecord r{};
#if defined(__CUDA_ARCH__)
  r.clock_end = static_cast<uint64_t>(clock64());
  r.clock_start = c0;
  r.sm = sm_id();
#endif
  r.ray = ray;
  r.t = hit.t;
  r.u = hit.u;
  r.v = hit.v;
  r.prim = hit.prim;
  r.status = hit.status;
  r.pixel = 0;
  r.event_count = h.count;
  *out = r;
  return h.overflow();
}

/// What the timing kernel keeps of a ray: enough to check it against the
/// recording kernel, and to keep the compiler from dropping the traversal.
struct TimedHit {
  float t;        // 4 bytes
  uint32_t prim;  // 4 bytes: kNoHit when missed
};
static_assert(sizeof(TimedHit) == 8);

/// Traces one ray with NullHooks (nothing recorded): the timing kernel's body.
TS_HD TS_INLINE TimedHit time_one_ray(const SceneView& s, const Ray& ray, const TraversalParams& prm,
                                      const ResumePoint* start) {
  NullHooks h;
  const Hit hit = traverse(s, ray, prm, h, start);
  TimedHit r;
  r.t = hit.t;
  r.prim = hit.prim;
  return r;
}

/// Per-pass totals the recording kernel keeps with atomics: how many rays
/// overflowed their slots and the largest event count among them.
struct PassStats {
  uint32_t overflowed;  // 4 bytes
  uint32_t max_count;   // 4 bytes: largest event_count of an overflowed ray
};

/// Arguments of the recording kernel (passed by value). All pointers are in
/// the memory the body runs in (device memory for the kernel). Slot k of a
/// pass is ray ids[k] of the batch (ids null: ray first + k) and owns events
/// slots[k*cap .. (k+1)*cap).
struct RecordArgs {
  SceneView scene;
  const Ray* rays = nullptr;            ///< the whole batch
  const uint32_t* pixel = nullptr;      ///< the whole batch; null: pixel 0
  const ResumePoint* resume = nullptr;  ///< the whole batch; may be null
  uint32_t resume_count = 0;
  const uint32_t* ids = nullptr;  ///< batch index of each slot; null: first + slot
  uint32_t first = 0;
  uint32_t n = 0;    ///< slots in this pass
  uint32_t cap = 0;  ///< events per slot
  uint32_t blocks = 0;
  bool any_hit = false;
  Event* slots = nullptr;       ///< n * cap events
  RayRecord* recs = nullptr;    ///< n records
  uint8_t* overflow = nullptr;  ///< n flags: 1 when the ray needed more than cap events
};

/// The recording kernel's body for slot k. Returns the overflow flag it wrote.
template <Method M>
TS_HD TS_INLINE bool record_slot(const RecordArgs& a, uint32_t k) {
  const uint32_t i = a.ids ? a.ids[k] : a.first + k;
  const TraversalParams prm = ray_params(M, a.blocks, a.any_hit);
  const ResumePoint* start = ray_start(M, a.blocks, a.resume, a.resume_count, i);
  RayRecord rec;
  const bool over = capture_one_ray(a.scene, a.rays[i], prm, start, a.slots + static_cast<uint64_t>(k) * a.cap, a.cap,
                                    &rec);
  rec.pixel = a.pixel ? a.pixel[i] : 0;
  a.recs[k] = rec;
  a.overflow[k] = over ? 1 : 0;
  return over;
}

/// Arguments of the timing kernel: ray i of the batch writes hits[i].
struct TimingArgs {
  SceneView scene;
  const Ray* rays = nullptr;
  const ResumePoint* resume = nullptr;
  uint32_t resume_count = 0;
  uint32_t n = 0;
  uint32_t blocks = 0;
  bool any_hit = false;
  TimedHit* hits = nullptr;
};

template <Method M>
TS_HD TS_INLINE void time_slot(const TimingArgs& a, uint32_t i) {
  const TraversalParams prm = ray_params(M, a.blocks, a.any_hit);
  a.hits[i] = time_one_ray(a.scene, a.rays[i], prm, ray_start(M, a.blocks, a.resume, a.resume_count, i));
}

/// Arguments of the compaction kernel: the events of every slot that did not
/// overflow go to packed[offsets[k] ..), in slot order (offsets from
/// pack_offsets in capture_driver.h).
struct CompactArgs {
  const Event* slots = nullptr;
  const RayRecord* recs = nullptr;
  const uint8_t* overflow = nullptr;
  const uint64_t* offsets = nullptr;  ///< n + 1 entries
  uint32_t n = 0;
  uint32_t cap = 0;
  Event* packed = nullptr;
};

/// Copies the events of slot k, element lane, lane + lanes, ... (a GPU block
/// strides over one slot; the host calls it with lane 0 of 1).
TS_HD TS_INLINE void compact_slot(const CompactArgs& a, uint32_t k, uint32_t lane, uint32_t lanes) {
  if (a.overflow[k]) return;
  const uint32_t count = a.recs[k].event_count;
  const Event* src = a.slots + static_cast<uint64_t>(k) * a.cap;
  Event* dst = a.packed + a.offsets[k];
  for (uint32_t e = lane; e < count; e += lanes) dst[e] = src[e];
}

}  // namespace ts::cuda
