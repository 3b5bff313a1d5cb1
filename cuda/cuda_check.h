#pragma once
// CUDA_CHECK around every CUDA runtime call (STYLE.md item 9). A failing call
// is reported as a UserError (the device, driver or memory the user has, not
// a bug in trailsim) naming the call, the CUDA error and where it happened.
#include <cuda_runtime_api.h>

#include <string>

#include "core/error.h"

namespace ts::cuda {

[[noreturn]] inline void cuda_fail(cudaError_t e, const char* call, const char* file, int line) {
  throw UserError(std::string("CUDA error: ") + cudaGetErrorString(e) + " (" + cudaGetErrorName(e) + ") in " + call +
                  " at " + file + ":" + std::to_string(line));
}

}  // namespace ts::cuda

#define CUDA_CHECK(call)                                                       \
  do {                                                                         \
    const cudaError_t ts_cuda_err_ = (call);                                   \
    if (ts_cuda_err_ != cudaSuccess) ::ts::cuda::cuda_fail(ts_cuda_err_, #call, __FILE__, __LINE__); \
  } while (0)
