#pragma once
// Events without a trace file: runs the traversal core with RecordingHooks
// (the recorder the capture uses) over a scene in memory and fills a
// MemoryRaySource, with a header as the capture would write it. For tests
// and benchmarks; `trailsim replay` reads trace files.
#include <span>
#include <string>

#include "core/traverse.h"
#include "rtl_model/source/ray_source.h"
#include "traces/trace.h"

namespace ts::rtl {

/// Traverses each ray (resume[i] as its start when given and block resume is
/// on) and appends it with its events and result to `out`; also gives `out`
/// the triangle -> primitive map of `view`.
void record_rays(const SceneView& view, std::span<const Ray> rays, const TraversalParams& prm, MemoryRaySource& out,
                 std::span<const ResumePoint> resume = {});

/// The header fields the unit model reads, for rays recorded from `view`.
/// `ray_type` is primary, shadow or diffuse; entry bits 0 are taken as 32.
TraceHeader header_for(const SceneView& view, const TraversalParams& prm, const std::string& ray_type,
                       uint32_t d_entry_bits = 0, uint32_t t_entry_bits = 0);

}  // namespace ts::rtl
