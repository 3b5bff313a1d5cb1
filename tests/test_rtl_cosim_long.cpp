// Co-simulation on the shared scenes at full size (issue 18; label long):
// conference (camera 0,300,0,1000,200,300,0,1,0,60) and dragon, 256x192,
// primary, shadow and diffuse rays, the hash method with the default and all
// blocks and the stack baseline: the RTL units take the same cycles ray by
// ray and give the same statistics as the C++ ones.
#include <gtest/gtest.h>

#include "test_rtl_cosim_util.h"

namespace ts::rtl::test {
namespace {

#if TRAILSIM_HAVE_RTL

void expect_cosim_full(const std::string& file, const std::string& camera) {
  TS_REQUIRE_SHARED_SCENES();
  const ts::test::Built& b = ts::test::built(ts::test::shared_scene(file));
  const SceneView view = b.view();
  for (const CosimCase& c : kCosimCases) {
    for (RayType type : {RayType::Primary, RayType::Shadow, RayType::Diffuse}) {
      SCOPED_TRACE(fmt::format("{}, {}, {} rays", file, c.name, ray_type_name(type)));
      auto wl = cosim_workload(b, c, type, 256, 192, camera);
      const CosimRun model = cosim_replay(wl->source, wl->header, view, "model");
      const CosimRun rtl = cosim_replay(wl->source, wl->header, view, "rtl");
      EXPECT_EQ(cosim_parting(model, rtl), "");
    }
  }
}

TEST(RtlCosimLong, ConferenceAt256x192) { expect_cosim_full("conference.glb", "0,300,0,1000,200,300,0,1,0,60"); }
TEST(RtlCosimLong, DragonAt256x192) { expect_cosim_full("dragon.glb", ""); }

#else

TEST(RtlCosimLong, SkippedWithoutVerilator) {
  GTEST_SKIP() << "skipped: this build has no Verilator (scripts/deps.sh installs it)";
}

#endif

}  // namespace
}  // namespace ts::rtl::test
