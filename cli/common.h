#pragma once
// Shared pieces of the subcommands: building a scene's BVH and hash from the
// same options everywhere, JSON output, atomic file writes.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>

#include "bvh/bvh.h"
#include "core/traverse.h"
#include "golden/golden.h"
#include "hash/mphf.h"
#include "rays/rays.h"
#include "scene/scene.h"

namespace ts {

struct BuildArgs {
  std::string scene = "default";
  BuildOptions bvh;
  HashOptions hash;
  std::string quality = "medium";
  std::string hash_scheme = "chd";
};

/// Adds SCENE (positional) and the BVH and hash options to a subcommand.
void add_build_options(CLI::App* app, BuildArgs& args, bool scene_positional = true);

struct RayArgs {
  std::string type = "primary";
  RayOptions opt;
  std::string camera;  ///< a view name (rays/views.h) or "ex,ey,ez,tx,ty,tz,ux,uy,uz,fov"; empty: auto
  std::string light;   ///< "x,y,z", empty: automatic
};

/// Adds --rays, --width, --height, --spp, --seed, --camera, --light.
void add_ray_options(CLI::App* app, RayArgs& args);
/// Parses the camera and light strings into args.opt (a view name goes to
/// opt.view, resolved against the scene when the rays are made).
void finish_ray_options(RayArgs& args);

/// A scene with its BVH and (when the tree can be keyed) its hash map.
struct Prepared {
  Scene scene;
  Bvh bvh;
  std::optional<PerfectHash> hash;
  std::string hash_error;  ///< why there is no hash map, when there is none
  /// Raw view for the traversal core. Hash fields are empty without a map.
  SceneView view() const;
};

/// The `trailsim check ... --ray N --explain` command line that explains ray
/// `ray` of a check run with these options under `cfg`: the same scene, tree,
/// hash and rays (every option that changes them, when not at its default).
std::string check_explain_command(const BuildArgs& build, const RayArgs& rays, const MethodConfig& cfg, uint64_t ray);

/// Loads, builds and hashes; progress on stderr when `progress`.
Prepared prepare(BuildArgs& args, bool progress);

/// JSON of the scene, BVH and hash (the `info` keys).
nlohmann::json describe(const Prepared& p);

/// Writes `text` to `path` atomically: a temporary file in the same folder,
/// then rename. Throws UserError naming the path on failure.
void write_file_atomic(const std::string& path, std::string_view text);
/// The temporary name write_file_atomic writes to (beside `path`), and the
/// rename that puts a finished temporary file in place (removing it and
/// throwing UserError when that fails): for writers that make the file
/// themselves (OpenEXR).
std::string temp_path_for(const std::string& path);
void commit_temp(const std::string& tmp, const std::string& path);

/// Prints a line on stderr, prefixed "trailsim: ".
void progress_line(const std::string& s);

}  // namespace ts
