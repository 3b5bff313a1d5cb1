#pragma once
// The ray explainer (`trailsim check SCENE ... --ray N --explain`): one ray
// of a batch, traced by one method through the traversal core with hooks that
// record every step, beside Embree's answer and the path from the root to the
// leaf that holds Embree's triangle. Nothing here re-runs the traversal loop:
// the steps are what the core's hooks saw (STYLE.md items 1-2).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bvh/bvh.h"
#include "core/traverse.h"
#include "golden/golden.h"
#include "rays/rays.h"
#include "scene/scene.h"

namespace ts {

/// One thing the traversal did, as a hook reported it.
struct ExplainStep {
  enum class Kind : uint8_t { Node, Leaf, Tri, Backtrack, TMaskCull, RestartFetch, ParentStep };
  Kind kind = Kind::Node;
  NodeRef ref = kNoRef;   ///< Node, Leaf: the node; Backtrack: the target; RestartFetch, ParentStep: the node read
  uint64_t key = 0;       ///< Node, Leaf, Backtrack: its key (0 where the method keeps none)
  float tmax = 0;         ///< the closest hit so far, before this step
  // Node: both child boxes as tested.
  bool hit[2] = {false, false};
  float tnear[2] = {0, 0}, tfar[2] = {0, 0};
  int descend = -1;       ///< Node: the child descended into, -1 for none
  bool postponed = false; ///< Node: the other child was hit too and postponed
  // Leaf: its triangle range.
  uint32_t first = 0, count = 0;
  // Tri: the triangle index, whether it became the closest hit, its detail.
  uint32_t tri = 0;
  uint32_t prim = kNoHit;  ///< Tri: the source triangle it holds
  bool tri_hit = false;
  TriTestDetail detail{};
  // Backtrack: levels and how the target was found; TMaskCull: bits removed.
  uint32_t distance = 0;
  Source source = Source::Stack;
  uint64_t bits = 0;
};

/// One node on the path from the root to a leaf holding Embree's triangle:
/// the box of the child on the path, its interval against the whole ray, and
/// what our traversal did there.
struct PathNode {
  NodeRef node = kNoRef;  ///< the inner node whose child box is on the path
  uint64_t key = 0;
  uint32_t level = 0;
  int child = 0;          ///< which of its children is on the path
  Aabb box;               ///< that child's box
  bool hit = false;       ///< the box test against [tmin, tmax of the ray]
  float tnear = 0, tfar = 0;
  int ours_step = -1;     ///< the step where our traversal fetched this node, or -1
  bool resumed_below = false;  ///< never fetched because the ray resumed in a leaf below it
};

struct EmbreePath {
  uint32_t tri = 0;        ///< index in the BVH's triangle array
  NodeRef leaf = kNoRef;
  uint64_t leaf_key = 0;
  std::vector<PathNode> nodes;  ///< root first
  int leaf_step = -1;      ///< the step where our traversal entered the leaf, or -1
  int tri_step = -1;       ///< the step where it tested the triangle, or -1
  int part_at = -1;        ///< index into nodes where the two part; nodes.size() for the leaf, -2 for none
  std::string part_why;    ///< what our traversal did there, in words
};

/// A triangle test of one triangle in float (the core's), in double and in
/// exact arithmetic (golden/exact.h).
struct TriExplain {
  uint32_t prim = kNoHit;
  Vec3 v[3];
  TriTestDetail f{};       ///< the core's float test against the whole ray (tmax of the ray)
  bool f_hit = false;
  double e_bc = 0, e_ca = 0, e_ab = 0;  ///< edge functions d . ((q - o) x (r - o)) in double
  double t_double = 0;     ///< the plane's t in double (NaN when parallel)
  bool hit_double = false; ///< all three double edge functions of one sign
  int exact_edge[3] = {0, 0, 0};  ///< exact signs of the edge functions of BC, CA, AB
  bool exact_hit = false;  ///< the ray hits it exactly, with t in [tmin, tmax)
  double exact_t = 0;      ///< the exact t, rounded to double for printing
};

struct Explanation {
  std::size_t index = 0;
  Ray ray{};
  RayType type = RayType::Primary;
  MethodConfig config;
  Hit ours;
  RefHit embree;                 ///< closest hit for any ray type (for shadow rays also `occluded`)
  RayVerdict verdict;
  std::vector<ExplainStep> steps;
  uint64_t start_key = 0;         ///< block resume: the key of the leaf the ray resumed in (0: from the root)
  uint32_t path_prim = kNoHit;    ///< the triangle the paths lead to (Embree's unless asked otherwise)
  std::vector<EmbreePath> paths;  ///< one per leaf holding it (several with spatial splits)
  std::vector<TriExplain> tris;   ///< Embree's triangle, then ours when it differs
};

/// Explains ray `i` of `batch` under `cfg`. `embree` gives Embree's answers.
/// The paths lead to the leaves of Embree's triangle, or of `path_prim` when
/// that is given (any triangle, to see where the traversal left it behind).
Explanation explain_ray(const Scene& scene, const Bvh& bvh, const SceneView& view, const RayBatch& batch,
                        std::size_t i, const MethodConfig& cfg, const EmbreeReference& embree,
                        uint32_t path_prim = kNoHit);

std::string explanation_text(const Explanation& e);
nlohmann::json explanation_json(const Explanation& e);

/// A float as decimal (9 significant digits, enough to read it back) and hex.
std::string float_both(float f);

}  // namespace ts
