#pragma once
// Shared pieces of the tests: the scene library beside the checkout, and a
// cache so each scene is loaded and built once per test program.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "core/traverse.h"
#include "hash/mphf.h"
#include "scene/scene.h"

namespace ts::test {

inline std::string shared_scene(const std::string& file) { return std::string(TRAILSIM_SHARED_SCENES) + "/" + file; }

/// Every scene of ../shared/scenes with its triangle count (its README).
inline const std::vector<std::string>& shared_scene_files() {
  static const std::vector<std::string> v = {"bunny.glb",  "armadillo.glb", "buddha.glb",      "conference.glb",
                                             "sponza.glb", "dragon.glb",    "dragon_res2.glb", "bunny.obj",
                                             "2CylinderEngine.glb"};
  return v;
}

#define TS_REQUIRE_SHARED_SCENES()                                                                   \
  do {                                                                                               \
    if (!std::filesystem::exists(ts::test::shared_scene("bunny.glb")))                               \
      GTEST_SKIP() << "skipped: ../shared/scenes is not beside the checkout (" TRAILSIM_SHARED_SCENES \
                      ")";                                                                           \
  } while (0)

/// Skips the test, saying so, when FILE is not in the scene library (a
/// library copied before FILE was added to it).
#define TS_REQUIRE_SHARED_SCENE(file)                                                                 \
  do {                                                                                               \
    TS_REQUIRE_SHARED_SCENES();                                                                      \
    if (!std::filesystem::exists(ts::test::shared_scene(file)))                                      \
      GTEST_SKIP() << "skipped: " << (file) << " is not in " TRAILSIM_SHARED_SCENES;                 \
  } while (0)

struct Built {
  Scene scene;
  Bvh bvh;
  PerfectHash hash;
  SceneView view() const {
    const HashView h = hash.view();
    return scene_view(bvh, hash.t.empty() ? nullptr : &h);
  }
};

/// Loads and builds a scene once per process (medium quality, leaves of 4).
inline const Built& built(const std::string& spec) {
  static std::map<std::string, std::unique_ptr<Built>> cache;
  auto& slot = cache[spec];
  if (!slot) {
    slot = std::make_unique<Built>();
    slot->scene = load_scene(spec);
    slot->bvh = build_bvh(slot->scene, BuildOptions{});
    if (slot->bvh.keys_valid) slot->hash = build_bvh_hash(slot->bvh, HashOptions{});
  }
  return *slot;
}

}  // namespace ts::test
