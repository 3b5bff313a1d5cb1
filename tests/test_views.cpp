// Named camera views (sim/rays/views.h, `--camera NAME`, `trailsim info`):
// auto is the automatic camera exactly, names resolve to the same numbers
// every time, generic views frame every vertex, unknown names are refused,
// curated views go only to the shared model they were made for, and every
// curated view looks at something (inside views: not into a wall).
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "cli/heatmap.h"
#include "core/error.h"
#include "rays/rays.h"
#include "rays/views.h"
#include "test_util.h"

namespace ts {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / fmt::format("trailsim_views_{}_{}", ::getpid(), counter()++);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  static int& counter() {
    static int n = 0;
    return n;
  }
  fs::path path_;
};

struct CliRun {
  int code = -1;
  std::string out;  // stdout, plus stderr when asked
};
CliRun run_cli(const std::string& args, bool with_stderr = true) {
  CliRun r;
  const std::string cmd = std::string(TRAILSIM_BINARY) + " " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

#define REQUIRE_BINARY()                                                                  \
  do {                                                                                    \
    if (!fs::exists(TRAILSIM_BINARY)) GTEST_SKIP() << "skipped: trailsim is not built yet"; \
  } while (0)

bool same_camera(const Camera& a, const Camera& b) {
  return std::memcmp(&a.eye, &b.eye, sizeof(Vec3)) == 0 && std::memcmp(&a.target, &b.target, sizeof(Vec3)) == 0 &&
         std::memcmp(&a.up, &b.up, sizeof(Vec3)) == 0 && std::memcmp(&a.fov_y_deg, &b.fov_y_deg, sizeof(float)) == 0;
}

bool same_rays(const RayBatch& a, const RayBatch& b) {
  return a.rays.size() == b.rays.size() &&
         std::memcmp(a.rays.data(), b.rays.data(), a.rays.size() * sizeof(Ray)) == 0 && a.pixel == b.pixel;
}

std::vector<std::string> names(const SceneViews& v) {
  std::vector<std::string> n;
  for (const View& x : v.views) n.push_back(x.name);
  return n;
}

const View* find_view(const SceneViews& v, const std::string& name) {
  for (const View& x : v.views)
    if (x.name == name) return &x;
  return nullptr;
}

/// The scene as an OBJ file, one vertex line per triangle corner.
void write_obj(const Scene& s, const fs::path& path) {
  std::ofstream f(path);
  for (const Vec3& v : s.positions) f << fmt::format("v {} {} {}\n", v.x, v.y, v.z);
  for (std::size_t t = 0; t < s.triangle_count(); ++t)
    f << fmt::format("f {} {} {}\n", 3 * t + 1, 3 * t + 2, 3 * t + 3);
}

const std::vector<std::string> kGeneric = {"auto", "front", "side", "top", "three_quarter"};

// ------------------------------------------------------------------ auto

TEST(Views, AutoIsTheAutomaticCameraExactly) {
  // A scene with its own camera (the procedural default) and the same
  // triangles without one: auto is what the rays used before views existed,
  // `scene.camera ? *scene.camera : auto_camera(bounds)`.
  Scene with = load_scene("default");
  ASSERT_TRUE(with.camera.has_value());
  Scene without = with;
  without.camera.reset();
  for (const Scene* s : {&with, &without}) {
    SCOPED_TRACE(s->camera ? "scene camera" : "no scene camera");
    const Camera before = s->camera ? *s->camera : auto_camera(s->bounds);
    EXPECT_TRUE(same_camera(view_camera(*s, "auto"), before));
    const SceneViews v = scene_views(*s);
    ASSERT_FALSE(v.views.empty());
    EXPECT_EQ(v.views[0].name, "auto");
    EXPECT_TRUE(same_camera(v.views[0].camera, before));
    EXPECT_EQ(v.views[0].source, s->camera ? "scene" : "generic");

    RayOptions implicit;  // no camera, no view named: the default
    implicit.width = 24;
    implicit.height = 18;
    RayOptions named = implicit;
    named.view = "auto";
    RayOptions numbers = implicit;
    numbers.camera = before;
    const RayBatch a = primary_rays(*s, implicit), b = primary_rays(*s, named), c = primary_rays(*s, numbers);
    EXPECT_TRUE(same_rays(a, b));
    EXPECT_TRUE(same_rays(a, c));
    // A different view gives different rays (the comparison can fail).
    named.view = "top";
    EXPECT_FALSE(same_rays(a, primary_rays(*s, named)));
  }
}

TEST(Views, CaptureWithCameraAutoIsByteIdentical) {
  REQUIRE_BINARY();
  TempDir dir;
  const std::string base = "capture default --rays diffuse --width 20 --height 15 --build-threads 1 --threads 1";
  const fs::path a = dir.path() / "a.trace", b = dir.path() / "b.trace", c = dir.path() / "c.trace";
  ASSERT_EQ(run_cli(base + " -o " + a.string()).code, 0);
  ASSERT_EQ(run_cli(base + " --camera auto -o " + b.string()).code, 0);
  ASSERT_EQ(run_cli(base + " --camera side -o " + c.string()).code, 0);
  auto bytes = [](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_EQ(bytes(a), bytes(b));
  EXPECT_NE(bytes(a), bytes(c));
}

// ------------------------------------------------------------------ names

TEST(Views, NamesResolveToTheSameNumbersEveryTime) {
  for (const std::string spec : {"default", "hairball", "tetra:subdiv=2"}) {
    SCOPED_TRACE(spec);
    const Scene s1 = load_scene(spec), s2 = load_scene(spec);
    const SceneViews a = scene_views(s1), b = scene_views(s2);
    EXPECT_EQ(names(a), kGeneric);  // procedural: no gltf, no curated views
    ASSERT_EQ(a.views.size(), b.views.size());
    for (std::size_t i = 0; i < a.views.size(); ++i) {
      SCOPED_TRACE(a.views[i].name);
      EXPECT_TRUE(same_camera(a.views[i].camera, b.views[i].camera));
      EXPECT_TRUE(same_camera(view_camera(s2, a.views[i].name), a.views[i].camera));
      EXPECT_FALSE(a.views[i].inside);  // every generic view stands outside the box
    }
    // Five different cameras.
    for (std::size_t i = 0; i < a.views.size(); ++i)
      for (std::size_t j = i + 1; j < a.views.size(); ++j)
        EXPECT_FALSE(same_camera(a.views[i].camera, a.views[j].camera)) << a.views[i].name << " " << a.views[j].name;
  }
}

TEST(Views, GenericViewsFrameEveryVertex) {
  // Contract of the framed views: every vertex inside a 4:3 image of the
  // view's fov, with the 5% margin, and no farther than needed: some vertex
  // touches the margin.
  for (const std::string spec : {"default", "hairball", "deep:levels=12"}) {
    SCOPED_TRACE(spec);
    const Scene s = load_scene(spec);
    for (const View& v : scene_views(s).views) {
      if (v.name == "auto") continue;
      SCOPED_TRACE(v.name);
      const Camera& c = v.camera;
      const Vec3 f = normalize(c.target - c.eye);
      const Vec3 r = normalize(cross(f, c.up));
      const Vec3 u = cross(r, f);
      const double th = std::tan(0.5 * double(c.fov_y_deg) * 3.14159265358979323846 / 180.0);
      double worst = 0;  // largest of |y| / (th depth) and |x| / (th aspect depth), over vertices
      double nearest = INFINITY;
      for (const Vec3& p : s.positions) {
        const Vec3 d = p - c.eye;
        const double depth = dot(d, f);
        nearest = std::min(nearest, depth);
        worst = std::max({worst, std::fabs(double(dot(d, u))) / (th * depth),
                          std::fabs(double(dot(d, r))) / (th * (4.0 / 3.0) * depth)});
      }
      EXPECT_GT(nearest, 0.0);
      EXPECT_LE(worst, 1.0 / 1.05 + 1e-4);
      EXPECT_GE(worst, 1.0 / 1.05 - 1e-3);
    }
  }
}

TEST(Views, IsViewName) {
  for (const char* s : {"auto", "three_quarter", "gltf", "gltf:1", "nave", "x"}) EXPECT_TRUE(is_view_name(s)) << s;
  for (const char* s : {"", "1,2,3", "0,300,0,1000,200,300,0,1,0,60", "-1", "+2", ".5", "3", "a,b"})
    EXPECT_FALSE(is_view_name(s)) << s;
}

TEST(Views, UnknownNameIsRefusedNamingTheKnownOnes) {
  const Scene s = load_scene("default");
  try {
    view_camera(s, "nope");
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--camera nope: no such view of default (known: auto, front, side, top, "
                                    "three_quarter); or give 10 numbers"));
  }
  RayOptions o;
  o.width = o.height = 4;
  o.view = "nope";
  EXPECT_THROW(primary_rays(s, o), UserError);
}

TEST(Views, UnknownNameExitsTwoFromTheCli) {
  REQUIRE_BINARY();
  for (const char* cmd : {"check", "capture"}) {
    SCOPED_TRACE(cmd);
    TempDir dir;
    const CliRun r = run_cli(fmt::format("{} default --camera nave --width 4 --height 4 --build-threads 1{}", cmd,
                                         std::string(cmd) == "capture" ? " -o " + (dir.path() / "x.trace").string()
                                                                       : ""));
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_THAT(r.out, HasSubstr("--camera nave: no such view of default (known: auto, front, side, top, "
                                 "three_quarter)"));
    EXPECT_FALSE(fs::exists(dir.path() / "x.trace"));
  }
  // A name that exists runs.
  const CliRun ok = run_cli("check default --camera top --width 8 --height 6 --build-threads 1 --method stack");
  EXPECT_EQ(ok.code, 0) << ok.out;
}

// ------------------------------------------------------------------ curated views and the guard

TEST(Views, ANamesakeOfASharedSceneGetsOnlyTheGenericViews) {
  // A procedural scene written to a file called conference.obj: named like
  // the shared scene, but not that model.
  TempDir dir;
  const fs::path path = dir.path() / "conference.obj";
  write_obj(load_scene("tetra:subdiv=2"), path);
  const Scene s = load_scene(path.string());
  const SceneViews v = scene_views(s);
  EXPECT_EQ(names(v), kGeneric);
  EXPECT_EQ(v.curated_for, "");
  EXPECT_THAT(v.curated_refused, HasSubstr("named like the shared scene 'conference' but not that model (it has "
                                           "331179 triangles"));
  EXPECT_THAT(v.curated_refused, HasSubstr("only the generic views"));
  try {
    view_camera(s, "inside");
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no such view"));
    EXPECT_THAT(e.what(), HasSubstr("not that model"));
  }
}

TEST(Views, CuratedViewsNeedTheTriangleCountAndTheBoxBoth) {
  // A stand-in with conference's file stem, triangle count and box gets its
  // views; off by one triangle, or with a box moved by 0.1% of its size,
  // it does not. (The triangles themselves play no part in the match.)
  Scene s;
  s.name = "/somewhere/else/conference.glb";
  s.source = "gltf";
  s.positions.assign(3 * 331179, Vec3{0, 0, 0});
  s.bounds.lo = {-1020.13f, -2.7924f, -1055.66f};
  s.bounds.hi = {1685.81f, 650.293f, 668.489f};
  const SceneViews ok = scene_views(s);
  EXPECT_EQ(ok.curated_for, "conference");
  EXPECT_EQ(ok.curated_refused, "");
  const View* inside = find_view(ok, "inside");
  ASSERT_NE(inside, nullptr);
  EXPECT_TRUE(same_camera(inside->camera, parse_camera("0,300,0,1000,200,300,0,1,0,60")));
  EXPECT_TRUE(inside->inside);
  EXPECT_EQ(inside->source, "curated");

  Scene fewer = s;
  fewer.positions.resize(3 * 331178);
  EXPECT_EQ(scene_views(fewer).curated_for, "");
  EXPECT_THAT(scene_views(fewer).curated_refused, HasSubstr("this file has 331178 triangles"));

  Scene moved = s;
  moved.bounds.lo.x += 0.001f * length(s.bounds.extent());
  EXPECT_EQ(scene_views(moved).curated_for, "");
  EXPECT_NE(scene_views(moved).curated_refused, "");

  Scene other_name = s;
  other_name.name = "/somewhere/else/conference_room.glb";
  EXPECT_EQ(scene_views(other_name).curated_for, "");
  EXPECT_EQ(scene_views(other_name).curated_refused, "");  // named like no shared scene: nothing to say
}

/// What the primary rays of one view see, traced by the core.
struct Look {
  double hit_fraction = 0, median_depth = 0;
};
Look look(const test::Built& b, const Camera& cam) {
  RayOptions o;
  o.width = 64;
  o.height = 48;
  o.camera = cam;
  const RayBatch batch = primary_rays(b.scene, o);
  const SceneView sv = b.view();
  TraversalParams prm;
  prm.method = Method::Stack;
  std::vector<float> depth;
  for (const Ray& r : batch.rays) {
    NullHooks none;
    const Hit h = traverse(sv, r, prm, none);
    if (h.hit()) depth.push_back(h.t);
  }
  Look l;
  l.hit_fraction = double(depth.size()) / double(batch.rays.size());
  if (!depth.empty()) {
    std::nth_element(depth.begin(), depth.begin() + depth.size() / 2, depth.end());
    l.median_depth = depth[depth.size() / 2];
  }
  return l;
}

TEST(Views, EverySharedSceneGetsItsCuratedViewsAndEachLooksAtSomething) {
  TS_REQUIRE_SHARED_SCENES();
  struct Want {
    const char* file;
    std::vector<std::string> curated;
  };
  const Want wants[] = {
      {"conference.glb", {"inside", "table", "corner"}}, {"sponza.glb", {"nave", "atrium", "gallery"}},
      {"bunny.glb", {"head"}},   {"bunny.obj", {"head"}},   {"armadillo.glb", {"head"}},
      {"buddha.glb", {"face"}},  {"dragon.glb", {"head"}},  {"dragon_res2.glb", {"head"}},
  };
  for (const Want& w : wants) {
    SCOPED_TRACE(w.file);
    const test::Built& b = test::built(test::shared_scene(w.file));
    const SceneViews v = scene_views(b.scene);
    EXPECT_EQ(v.curated_for, fs::path(w.file).stem().string());
    std::vector<std::string> want = kGeneric;
    want.insert(want.end(), w.curated.begin(), w.curated.end());
    EXPECT_EQ(names(v), want);
    const float size = length(b.scene.bounds.extent());
    for (const View& x : v.views) {
      SCOPED_TRACE(x.name);
      const Look l = look(b, x.camera);
      std::printf("  %-16s %-14s %-7s %5.1f%% hit, median depth %.3g of the box's diagonal\n", w.file,
                  x.name.c_str(), x.inside ? "inside" : "outside", 100 * l.hit_fraction, l.median_depth / size);
      if (x.source != "curated") {
        EXPECT_GT(l.hit_fraction, 0.05);
        continue;
      }
      // Close-ups fill much of the image; inside views hit in (nearly) every
      // direction and not from up against a wall.
      EXPECT_GT(l.hit_fraction, 0.3);
      const bool interior = w.curated[0] != "head" && w.curated[0] != "face";
      EXPECT_EQ(x.inside, interior);
      if (interior) {
        EXPECT_GT(l.hit_fraction, 0.9);
        EXPECT_GT(l.median_depth, 0.05 * size);
      }
    }
  }
}

// ------------------------------------------------------------------ trailsim info

TEST(Views, InfoListsTheViewsAndMapsThem) {
  REQUIRE_BINARY();
  TempDir dir;
  const CliRun r = run_cli(fmt::format("info default --json --build-threads 1 --view-maps {} --map-width 16 "
                                       "--map-height 12 --map-camera mine=0,18,62,0,2,0,0,1,0,45",
                                       dir.path().string()),
                           false);
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const Scene s = load_scene("default");
  const SceneViews v = scene_views(s);
  ASSERT_EQ(j["views"].size(), v.views.size());
  for (std::size_t i = 0; i < v.views.size(); ++i) {
    const auto& e = j["views"][i];
    const Camera& c = v.views[i].camera;
    EXPECT_EQ(e["name"], v.views[i].name);
    EXPECT_EQ(e["inside"], v.views[i].inside);
    EXPECT_EQ(e["source"], v.views[i].source);
    const std::vector<float> want = {c.eye.x,    c.eye.y,    c.eye.z, c.target.x, c.target.y,
                                     c.target.z, c.up.x,     c.up.y,  c.up.z,     c.fov_y_deg};
    ASSERT_EQ(e["camera"].size(), 10u);
    for (int k = 0; k < 10; ++k) EXPECT_EQ(e["camera"][k].get<float>(), want[k]) << k;  // exact round trip
  }
  EXPECT_TRUE(j["curated_views"]["for"].is_null());
  // One map per view and one for --map-camera; its hit fraction is the share
  // of finite depth pixels in the file it wrote.
  ASSERT_EQ(j["view_maps"]["views"].size(), v.views.size() + 1);
  for (const auto& m : j["view_maps"]["views"]) {
    const std::string name = m["name"];
    SCOPED_TRACE(name);
    const ExrImage img = read_exr((dir.path() / (name + ".exr")).string());
    ASSERT_EQ(img.width, 16u);
    ASSERT_EQ(img.height, 12u);
    ASSERT_EQ(img.names, (std::vector<std::string>{"depth", "facing"}));
    const auto finite =
        std::count_if(img.planes[0].begin(), img.planes[0].end(), [](float x) { return std::isfinite(x); });
    EXPECT_DOUBLE_EQ(m["hit_fraction"].get<double>(), double(finite) / (16.0 * 12.0));
    for (float f : img.planes[1]) {
      if (std::isfinite(f)) {
        EXPECT_TRUE(f >= 0 && f <= 1.0001f) << f;
      }
    }
    EXPECT_TRUE(fs::exists(dir.path() / (name + ".exr.f32.json")));
  }
  // The text form lists every view too.
  const CliRun t = run_cli("info default --build-threads 1", false);
  ASSERT_EQ(t.code, 0);
  for (const std::string& n : kGeneric) EXPECT_THAT(t.out, HasSubstr("  " + n + " "));
  // Bad --map-camera and a missing folder are refused.
  EXPECT_EQ(run_cli("info default --view-maps /nonexistent/dir").code, 2);
  EXPECT_EQ(run_cli(fmt::format("info default --view-maps {} --map-camera 1,2,3", dir.path().string())).code, 2);
}

}  // namespace
}  // namespace ts
