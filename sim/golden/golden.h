#pragma once
// The golden model: every method of the traversal core run over a ray batch
// and checked against Embree's own intersector (rtcIntersect1 / rtcOccluded1,
// robust mode) on the same triangles.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "core/traverse.h"
#include "golden/stats.h"
#include "rays/rays.h"
#include "scene/scene.h"

namespace ts {

/// Embree's answer for one ray: closest hit (prim, t) or occluded.
struct RefHit {
  uint32_t prim = kNoHit;
  float t = INFINITY;
  bool occluded = false;
};

class EmbreeReference {
 public:
  explicit EmbreeReference(const Scene& scene);
  ~EmbreeReference();
  EmbreeReference(const EmbreeReference&) = delete;
  EmbreeReference& operator=(const EmbreeReference&) = delete;
  RefHit intersect(const Ray& r) const;
  RefHit occluded(const Ray& r) const;
  /// All rays of a batch, in parallel over `threads` (0: all cores).
  std::vector<RefHit> trace(const RayBatch& batch, unsigned threads) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct MethodConfig {
  Method method = Method::Hash;
  uint32_t blocks = 0;
  std::string name() const;
};

/// Every method and block combination: stack, restart, parent, and hash with
/// each of the 32 subsets of its building blocks.
std::vector<MethodConfig> all_method_configs();

/// How one ray's result compares with Embree's (judge_ray).
enum class VerdictKind : uint8_t {
  Agree,        ///< same answer
  Mismatch,     ///< ours is wrong, or nothing shows that it is right
  EmbreeWrong,  ///< the answers differ and exact arithmetic shows Embree's is the wrong one
  Tie,          ///< another triangle at the same distance, and both hold the hit point
};
struct RayVerdict {
  VerdictKind kind = VerdictKind::Agree;
  std::string why;  ///< in words, for every kind but Agree
};

/// Compares our result `h` for `ray` with Embree's `rf` (any-hit rays compare
/// occlusion only); where they differ, exact arithmetic on the float inputs
/// decides, never a tolerance (the rules are in golden/judge.cpp). `scene`
/// holds the source triangles.
RayVerdict judge_ray(const Scene& scene, const Ray& ray, bool any_hit, const Hit& h, const RefHit& rf);

struct CheckResult {
  MethodConfig config;
  uint64_t rays = 0;
  uint64_t mismatches = 0;
  std::vector<std::string> examples;  ///< first few mismatches in words
  std::vector<uint64_t> example_rays; ///< the batch index of each of them (for `check --ray N --explain`)
  /// Rays where the answers differ and exact arithmetic shows Embree wrong
  /// (VerdictKind::EmbreeWrong): counted apart, with examples, not as mismatches.
  uint64_t reference_misses = 0;
  std::vector<std::string> reference_examples;
  /// Rays where Embree names another triangle that the ray hits exactly at
  /// exactly the same point as ours (VerdictKind::Tie: a shared edge, a
  /// duplicated or coincident face): either is a correct closest hit.
  uint64_t equal_t_ties = 0;
  std::vector<std::string> tie_examples;
  TraversalCounts counts;
  StateBits bits;
  double seconds = 0;
  std::string refused;  ///< non-empty when the method cannot run on this tree
  nlohmann::json to_json() const;
};

/// Relative t tolerance within which our t and Embree's for the same triangle
/// agree. Different triangles are never compared with it: judge_ray decides
/// those exactly.
inline constexpr float kCheckTolerance = 1e-4f;

/// Runs `cfg` over `batch` and compares with `ref`. `scene` gives the source
/// triangles for the tie test (two triangles hit at the same t on an edge).
CheckResult run_check(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayBatch& batch,
                      const std::vector<RefHit>& ref, const MethodConfig& cfg, unsigned threads);

/// The check of several configs over one generated batch.
struct StreamedCheck {
  std::vector<CheckResult> results;  ///< one per config, in the order given
  uint64_t rays = 0;                 ///< rays made and checked
  uint64_t not_generated = 0;        ///< secondary rays not made (their primary ray missed)
};

/// run_check of every config of `cfgs` over the rays `gen` makes, `window`
/// primary rays at a time: a window's rays are made, traced by `ref` and by
/// every config on `threads` threads (0: all cores), and only the running
/// counts and the first examples stay, so memory does not grow with the
/// batch. Each result equals run_check's over make_rays' batch but for its
/// seconds (the sum of its windows' tracing, on all threads); examples name a
/// ray by its place in the whole batch. `ref` must be built on `scene`.
StreamedCheck run_check_streamed(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayGenerator& gen,
                                 const EmbreeReference& ref, const std::vector<MethodConfig>& cfgs, unsigned threads,
                                 uint64_t window = uint64_t(1) << 16);

/// Traverses one ray of a batch with a method, hooks given (resume points
/// used when the block is on and the batch has them).
template <class H>
Hit trace_one(const SceneView& view, const RayBatch& batch, std::size_t i, const MethodConfig& cfg, H& hooks) {
  TraversalParams prm;
  prm.method = cfg.method;
  prm.blocks = cfg.blocks;
  prm.any_hit = batch.type == RayType::Shadow;
  const ResumePoint* start = nullptr;
  if (cfg.method == Method::Hash && (cfg.blocks & kBlockResume) && i < batch.resume.size())
    start = &batch.resume[i];
  return traverse(view, batch.rays[i], prm, hooks, start);
}

}  // namespace ts
