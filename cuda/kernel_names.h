#pragma once
// The kernels of cuda/kernels.cu by the names ptxas reports (extern "C", so
// unmangled) and what each one is: regs.json, `trailsim regs` and the tests
// read them from here.
#include <array>

namespace ts::cuda {

struct KernelName {
  const char* symbol;  ///< the kernel's name in the cubin and in ptxas output
  const char* method;  ///< stack, restart, parent, hash; "-" for helpers
  const char* kind;    ///< recording (RecordingHooks), timing (NullHooks), compaction
};

inline constexpr std::array<KernelName, 9> kKernels = {{
    {"trailsim_record_stack", "stack", "recording"},
    {"trailsim_record_restart", "restart", "recording"},
    {"trailsim_record_parent", "parent", "recording"},
    {"trailsim_record_hash", "hash", "recording"},
    {"trailsim_time_stack", "stack", "timing"},
    {"trailsim_time_restart", "restart", "timing"},
    {"trailsim_time_parent", "parent", "timing"},
    {"trailsim_time_hash", "hash", "timing"},
    {"trailsim_compact_events", "-", "compaction"},
}};

/// Threads per block of the per-ray kernels and of the compaction kernel.
inline constexpr unsigned kRayBlockThreads = 128;
inline constexpr unsigned kCompactThreads = 128;

}  // namespace ts::cuda
