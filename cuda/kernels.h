#pragma once
// Launchers of the kernels in kernels.cu, callable from code g++ compiles (no
// CUDA types: the stream is a cudaStream_t passed as void*). Each launcher
// checks the launch (CUDA_CHECK on cudaGetLastError) and throws UserError on
// a failure; the kernels run asynchronously on `stream`.
#include <cstdint>
#include <string>

#include "core/methods.h"
#include "cuda/kernel_body.h"

namespace ts::cuda {

/// Recording kernel of method m over a.n slots; `stats` (device memory,
/// zeroed by the caller) receives the overflow count and largest count.
void launch_record(Method m, const RecordArgs& a, PassStats* stats, void* stream);

/// Timing kernel of method m over a.n rays (NullHooks: nothing recorded).
void launch_time(Method m, const TimingArgs& a, void* stream);

/// Packs the events of the slots that did not overflow (one block per slot).
void launch_compact(const CompactArgs& a, void* stream);

/// Empty when this binary holds code the current device can run; else the
/// CUDA error in words (for example no kernel image for its architecture).
std::string kernel_image_error();

}  // namespace ts::cuda
