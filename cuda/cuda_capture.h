#pragma once
// The GPU capture and timing, as plain C++ (no CUDA types): what
// `trailsim capture --device cuda` and the tools of cuda/ call. The kernels
// run the one traversal core with the one recorder (kernel_body.h); a GPU
// trace of a batch has the same event streams as the host capture of it.
//
// Every CUDA failure is a UserError carrying the CUDA error string.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/traverse.h"
#include "cuda/capture_driver.h"
#include "cuda/kernel_body.h"
#include "golden/golden.h"
#include "rays/rays.h"
#include "traces/capture.h"
#include "traces/trace.h"

namespace ts {

/// True when a CUDA device can run this build's kernels (a device is present,
/// the driver is new enough and the binary holds code for its architecture);
/// otherwise false and, when `why` is not null, the reason in words.
bool cuda_device_available(std::string* why, int device = 0);

/// The entry point cli/cmd_capture.cpp declares (weak): the same as
/// cuda_device_available for device 0.
bool cuda_capture_available(std::string* why);

struct CudaDeviceInfo {
  int device = 0;
  std::string name;
  uint32_t sm_count = 0;
  uint32_t clock_khz = 0;
  uint32_t compute_capability = 0;  ///< major * 10 + minor, e.g. 90
  uint64_t global_memory_bytes = 0;
  uint32_t driver_version = 0, runtime_version = 0;  ///< e.g. 13000 for 13.0
};

/// Describes `device`; UserError when there is none.
CudaDeviceInfo cuda_device_info(int device = 0);

/// Sets a trace header's producer to "cuda" and fills its device fields.
void fill_cuda_header(TraceHeader& h, const CudaDeviceInfo& info);

struct CudaCaptureOptions {
  int device = 0;
  uint32_t max_events_per_ray = 1u << 22;   ///< a ray needing more fails the capture (UserError)
  uint32_t initial_events_per_ray = 1024;   ///< per-ray buffer of the first pass; overflowed rays are retried
  /// Device memory for the event slots of a pass; 0: a quarter of the free
  /// memory, at most 2 GiB.
  uint64_t max_buffer_bytes = 0;
};

struct CudaCaptureStats {
  uint64_t rays = 0;
  uint64_t events = 0;
  uint32_t passes = 0;            ///< kernel launches of the recording kernel
  uint64_t overflowed_rays = 0;   ///< rays recorded again with a bigger buffer
  uint32_t max_events = 0;        ///< most events any one ray produced
  uint32_t largest_buffer = 0;    ///< largest per-ray buffer (events) a pass used
  double kernel_ms = 0;           ///< recording and compaction kernels (cudaEvent timing)
  double seconds = 0;             ///< all of it: uploads, kernels, copies, retries
};

struct CudaCaptureResult {
  std::vector<RayRecord> records;  ///< one per ray of the batch, in order
  std::vector<Event> events;       ///< all events, ray after ray
  std::vector<uint64_t> offsets;   ///< rays + 1 entries: ray i's events are events[offsets[i] .. offsets[i+1])
  CudaDeviceInfo device;
  CudaCaptureStats stats;
  std::span<const Event> events_of(std::size_t i) const {
    return {events.data() + offsets[i], events.data() + offsets[i + 1]};
  }
};

/// Records every ray of `batch` with method `cfg` on the GPU and hands the
/// rays to `sink` block by block, in ray order. `view` is the host arrays
/// and sizes (copied to the device here). Throws UserError on a CUDA failure,
/// on a method the view cannot serve (hash without a map), and when a ray
/// needs more than max_events_per_ray events (naming how many did and the
/// largest count needed).
CudaCaptureStats cuda_capture_blocks(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                                     const CudaCaptureOptions& opt, const cuda::BlockSink& sink,
                                     CudaDeviceInfo* info = nullptr);

/// The whole capture in memory.
CudaCaptureResult cuda_capture(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                               const CudaCaptureOptions& opt);
CudaCaptureResult cuda_capture(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                               uint32_t max_events_per_ray);

/// capture_host's GPU twin (traces/capture.h): the same header (producer and
/// device fields filled in here), the same writer, the same options
/// (config, chunk_rays, max_events_per_ray, threads for compression,
/// zstd_level, progress).
CaptureResult capture_cuda(const SceneView& view, const RayBatch& batch, const TraceHeader& header,
                           const std::string& path, const CaptureOptions& opt, int device = 0);

struct CudaTimingOptions {
  int device = 0;
  uint32_t min_launches = 3;    ///< timed launches at least (after one untimed warm-up)
  uint32_t max_launches = 200;
  double min_seconds = 0.25;    ///< keep launching until this much kernel time is measured
};

struct CudaTiming {
  uint64_t rays = 0;                 ///< per launch
  uint32_t launches = 0;             ///< timed launches
  double kernel_seconds = 0;         ///< sum over the timed launches (cudaEvent timing)
  double rays_per_second = 0;        ///< rays * launches / kernel_seconds
  double best_launch_seconds = 0;    ///< the fastest timed launch (cudaEvent timing)
  double best_rays_per_second = 0;   ///< rays / best_launch_seconds: "best of N" as papers report it
  std::vector<cuda::TimedHit> hits;  ///< per ray, from the last launch
  CudaDeviceInfo device;
};

/// Times the NullHooks kernel of `cfg` over `batch` (no recording).
CudaTiming cuda_time_rays(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg,
                          const CudaTimingOptions& opt = {});
/// cuda_time_rays(...).rays_per_second.
double cuda_rays_per_second(const SceneView& view, const RayBatch& batch, const MethodConfig& cfg);

}  // namespace ts
