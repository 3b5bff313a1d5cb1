// Long run (ctest label "long"; scripts/test.sh --long): every scene, every
// ray type, every method and block combination, at least 65,536 rays each,
// zero mismatches against Embree.
#include <gtest/gtest.h>

#include "golden/golden.h"
#include "rays/rays.h"
#include "test_util.h"

using namespace ts;

namespace {

constexpr std::size_t kRays = 65536;

// Enough rays of `type`: 256x256 primary rays, with more samples per pixel
// until the secondary rays (one per primary hit) reach kRays.
RayBatch enough_rays(const test::Built& b, RayType type) {
  const SceneView v = b.view();
  RayOptions o;
  o.width = 256;
  o.height = 256;
  for (o.spp = 1; o.spp <= 64; o.spp *= 2) {
    RayBatch batch = make_rays(type, b.scene, b.bvh, v, o);
    if (batch.rays.size() >= kRays) return batch;
  }
  ADD_FAILURE() << "could not make " << kRays << " rays";
  return {};
}

void run_scene(const std::string& spec) {
  const auto& b = test::built(spec);
  const SceneView v = b.view();
  EmbreeReference ref(b.scene);
  for (RayType t : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
    const RayBatch batch = enough_rays(b, t);
    ASSERT_GE(batch.rays.size(), kRays);
    const auto expect = ref.trace(batch, 0);
    for (const MethodConfig& cfg : all_method_configs()) {
      const CheckResult r = run_check(b.scene, b.bvh, v, batch, expect, cfg, 0);
      ASSERT_EQ(r.refused, "");
      EXPECT_EQ(r.mismatches, 0u) << spec << " " << ray_type_name(t) << " " << cfg.name() << ": "
                                  << (r.examples.empty() ? "" : r.examples[0]);
    }
  }
}

class LongCheck : public ::testing::TestWithParam<std::string> {};

TEST_P(LongCheck, AtLeast64kRaysEachZeroMismatches) {
  const std::string& p = GetParam();
  if (p.find('/') != std::string::npos) TS_REQUIRE_SHARED_SCENE(p.substr(p.find_last_of('/') + 1));
  run_scene(GetParam());
}

std::vector<std::string> long_scenes() {
  // plates: the flat axis-aligned parts of CAD assemblies (2CylinderEngine.glb,
  // which the shared list holds), plain and with duplicated and coincident faces.
  std::vector<std::string> v = {"default", "hairball", "plates", "plates:dup=1,overlap=1"};
  for (const auto& f : test::shared_scene_files()) v.push_back(test::shared_scene(f));
  return v;
}

INSTANTIATE_TEST_SUITE_P(All, LongCheck, ::testing::ValuesIn(long_scenes()), [](const auto& info) {
  std::string n = info.param.substr(info.param.find_last_of('/') + 1);
  for (char& c : n)
    if (!isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

}  // namespace
