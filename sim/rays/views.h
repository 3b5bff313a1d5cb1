#pragma once
// Named camera views of a scene (`--camera NAME`): generic views that any
// scene gets from its bounding box, the scene's own camera, and curated views
// shipped for the shared scenes (../shared/scenes), including views from
// inside the interiors. A curated view is bound to one model: its file stem
// AND its triangle count and bounding box must match, so another file that
// happens to be called conference.glb gets only the generic views.
#include <string>
#include <vector>

#include "core/vec.h"
#include "scene/scene.h"

namespace ts {

struct View {
  std::string name;
  Camera camera;
  /// The eye lies strictly inside the scene's bounding box (computed, for
  /// every view alike): a view from inside an interior, or one among the parts.
  bool inside = false;
  /// Where the camera comes from: "generic" (computed from the scene's box and
  /// vertices, as for any scene), "scene" (the scene's own camera: the glTF
  /// file's first perspective camera, or the procedural generator's), or
  /// "curated" (the table in views.cpp, for one shared scene).
  std::string source;
  std::string description;  ///< one line, for `trailsim info`
};

struct SceneViews {
  std::vector<View> views;  ///< "auto" first, then the generic, scene and curated views
  /// The shared scene whose curated views this scene got (its file stem), or
  /// empty.
  std::string curated_for;
  /// Why a scene named like a shared one got no curated views (the count or
  /// bounds that differ), or empty.
  std::string curated_refused;
};

/// Every named view of `scene`. Deterministic: the same scene gives the same
/// cameras bit for bit.
SceneViews scene_views(const Scene& scene);

/// The camera of view `name` of `scene`. "auto" is the camera the rays use
/// without --camera: the scene's own camera when it has one, else
/// auto_camera(bounds). An unknown name is a UserError naming the known ones.
Camera view_camera(const Scene& scene, const std::string& name);

/// True when a --camera value is a view name rather than the 10 numbers: it
/// has no comma and does not start like a number.
bool is_view_name(const std::string& s);

}  // namespace ts
