#include "rtl_model/source/record.h"

#include <vector>

#include "golden/stats.h"

namespace ts::rtl {

void record_rays(const SceneView& view, std::span<const Ray> rays, const TraversalParams& prm, MemoryRaySource& out,
                 std::span<const ResumePoint> resume) {
  std::vector<Event> buf(4096);
  const bool use_resume = prm.method == Method::Hash && (prm.blocks & kBlockResume);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const ResumePoint* start = use_resume && i < resume.size() ? &resume[i] : nullptr;
    RecordingHooks h;
    Hit hit;
    for (;;) {
      h = RecordingHooks{};
      h.out = buf.data();
      h.capacity = static_cast<uint32_t>(buf.size());
      hit = traverse(view, rays[i], prm, h, start);
      if (!h.overflow()) break;
      buf.resize(std::size_t(h.count) * 2);
    }
    RayRecord rec{};
    rec.ray = rays[i];
    rec.t = hit.t;
    rec.u = hit.u;
    rec.v = hit.v;
    rec.prim = hit.prim;
    rec.status = hit.status;
    rec.pixel = static_cast<uint32_t>(i);
    out.add(rec, std::span<const Event>(buf.data(), h.count));
  }
  std::vector<uint32_t> prims(view.tri_count);
  for (uint32_t t = 0; t < view.tri_count; ++t) prims[t] = view.tris[t].prim;
  out.set_tri_prims(std::move(prims));
}

TraceHeader header_for(const SceneView& view, const TraversalParams& prm, const std::string& ray_type,
                       uint32_t d_entry_bits, uint32_t t_entry_bits) {
  TraceHeader h;
  h.scene = "in memory";
  h.depth = view.depth;
  h.inner_nodes = view.node_count;
  h.leaves = view.leaf_count;
  h.triangles = view.tri_count;
  h.hash_d_size = view.hash.d_size;
  h.hash_t_size = view.hash.t_size;
  h.hash_d_entry_bits = d_entry_bits;
  h.hash_t_entry_bits = t_entry_bits;
  h.method = method_name(prm.method);
  h.blocks = prm.method == Method::Hash ? prm.blocks : 0u;
  h.ray_type = ray_type;
  return h;
}

}  // namespace ts::rtl
