// The CUDA kernels: one thread per ray, each running the per-ray body of
// kernel_body.h (the traversal core with RecordingHooks or NullHooks). One
// kernel per method and purpose, with the method a compile-time constant, so
// that ptxas reports the registers, spills and stack frame each method needs
// (regs.json). Names are extern "C" so the reports read without demangling.
#include <cuda_runtime.h>

#include <string>

#include "cuda/cuda_check.h"
#include "cuda/kernel_body.h"
#include "cuda/kernel_names.h"
#include "cuda/kernels.h"

namespace ts::cuda {
namespace {

template <Method M>
__device__ __forceinline__ void record_kernel(const RecordArgs& a, PassStats* stats) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= a.n) return;
  if (record_slot<M>(a, k)) {
    atomicAdd(&stats->overflowed, 1u);
    atomicMax(&stats->max_count, a.recs[k].event_count);
  }
}

template <Method M>
__device__ __forceinline__ void time_kernel(const TimingArgs& a) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < a.n) time_slot<M>(a, i);
}

}  // namespace
}  // namespace ts::cuda

using ts::Method;
using ts::cuda::CompactArgs;
using ts::cuda::PassStats;
using ts::cuda::RecordArgs;
using ts::cuda::TimingArgs;

extern "C" {
__global__ void trailsim_record_stack(RecordArgs a, PassStats* s) { ts::cuda::record_kernel<Method::Stack>(a, s); }
__global__ void trailsim_record_restart(RecordArgs a, PassStats* s) { ts::cuda::record_kernel<Method::Restart>(a, s); }
__global__ void trailsim_record_parent(RecordArgs a, PassStats* s) { ts::cuda::record_kernel<Method::Parent>(a, s); }
__global__ void trailsim_record_hash(RecordArgs a, PassStats* s) { ts::cuda::record_kernel<Method::Hash>(a, s); }
__global__ void trailsim_time_stack(TimingArgs a) { ts::cuda::time_kernel<Method::Stack>(a); }
__global__ void trailsim_time_restart(TimingArgs a) { ts::cuda::time_kernel<Method::Restart>(a); }
__global__ void trailsim_time_parent(TimingArgs a) { ts::cuda::time_kernel<Method::Parent>(a); }
__global__ void trailsim_time_hash(TimingArgs a) { ts::cuda::time_kernel<Method::Hash>(a); }
__global__ void trailsim_compact_events(CompactArgs a) {
  for (uint32_t k = blockIdx.x; k < a.n; k += gridDim.x) ts::cuda::compact_slot(a, k, threadIdx.x, blockDim.x);
}
}

namespace ts::cuda {
namespace {

unsigned ray_grid(uint32_t n) { return (n + kRayBlockThreads - 1) / kRayBlockThreads; }

}  // namespace

void launch_record(Method m, const RecordArgs& a, PassStats* stats, void* stream) {
  if (a.n == 0) return;
  const auto st = static_cast<cudaStream_t>(stream);
  const unsigned g = ray_grid(a.n);
  switch (m) {
    case Method::Stack: trailsim_record_stack<<<g, kRayBlockThreads, 0, st>>>(a, stats); break;
    case Method::Restart: trailsim_record_restart<<<g, kRayBlockThreads, 0, st>>>(a, stats); break;
    case Method::Parent: trailsim_record_parent<<<g, kRayBlockThreads, 0, st>>>(a, stats); break;
    case Method::Hash: trailsim_record_hash<<<g, kRayBlockThreads, 0, st>>>(a, stats); break;
  }
  CUDA_CHECK(cudaGetLastError());
}

void launch_time(Method m, const TimingArgs& a, void* stream) {
  if (a.n == 0) return;
  const auto st = static_cast<cudaStream_t>(stream);
  const unsigned g = ray_grid(a.n);
  switch (m) {
    case Method::Stack: trailsim_time_stack<<<g, kRayBlockThreads, 0, st>>>(a); break;
    case Method::Restart: trailsim_time_restart<<<g, kRayBlockThreads, 0, st>>>(a); break;
    case Method::Parent: trailsim_time_parent<<<g, kRayBlockThreads, 0, st>>>(a); break;
    case Method::Hash: trailsim_time_hash<<<g, kRayBlockThreads, 0, st>>>(a); break;
  }
  CUDA_CHECK(cudaGetLastError());
}

void launch_compact(const CompactArgs& a, void* stream) {
  if (a.n == 0) return;
  // One block per slot, up to the grid limit; blocks stride beyond it.
  const unsigned g = a.n < (1u << 30) ? a.n : (1u << 30);
  trailsim_compact_events<<<g, kCompactThreads, 0, static_cast<cudaStream_t>(stream)>>>(a);
  CUDA_CHECK(cudaGetLastError());
}

std::string kernel_image_error() {
  cudaFuncAttributes attr;
  const cudaError_t e = cudaFuncGetAttributes(&attr, trailsim_record_hash);
  if (e == cudaSuccess) return {};
  (void)cudaGetLastError();  // not sticky; clear it so later calls start clean
  return std::string(cudaGetErrorString(e)) + " (" + cudaGetErrorName(e) + ")";
}

}  // namespace ts::cuda
