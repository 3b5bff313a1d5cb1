// Scene loaders: glTF (hand-made files with every accessor and primitive
// variant), OBJ, the scene library, bad inputs, and the procedural scenes.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

#include "bvh/bvh.h"
#include "core/error.h"
#include "scene/procedural.h"
#include "scene/scene.h"
#include "test_util.h"

namespace ts {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// ---------------------------------------------------------------------------
// Helpers: a temporary folder, files, and a small glTF writer.

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            fmt::format("trailsim_test_scene_{}_{}_{}", info->test_suite_name(), info->name(), ::getpid());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

/// Builds a .gltf with one base64 buffer. Views and accessors are added one
/// by one; meshes, nodes and scenes are given as JSON text.
class Gltf {
 public:
  /// Appends BYTES (4-byte aligned) as a buffer view; returns its index.
  int view(const std::string& bytes, std::size_t stride = 0) {
    while (bin_.size() % 4) bin_.push_back('\0');
    std::string v = fmt::format(R"({{"buffer":0,"byteOffset":{},"byteLength":{})", bin_.size(), bytes.size());
    if (stride) v += fmt::format(R"(,"byteStride":{})", stride);
    v += "}";
    bin_ += bytes;
    views_.push_back(v);
    return int(views_.size() - 1);
  }
  int accessor(int view, std::size_t offset, int component, std::size_t count, const char* type) {
    accessors_.push_back(fmt::format(R"({{"bufferView":{},"byteOffset":{},"componentType":{},"count":{},"type":"{}"}})",
                                     view, offset, component, count, type));
    return int(accessors_.size() - 1);
  }
  int positions(const std::vector<float>& xyz) {
    return accessor(view(bytes_of(xyz)), 0, 5126, xyz.size() / 3, "VEC3");
  }
  template <class T>
  int indices(const std::vector<T>& ix) {
    const int comp = sizeof(T) == 1 ? 5121 : sizeof(T) == 2 ? 5123 : 5125;
    return accessor(view(bytes_of(ix)), 0, comp, ix.size(), "SCALAR");
  }
  template <class T>
  static std::string bytes_of(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  /// The whole file; BODY holds the meshes, nodes, scenes etc. as JSON members.
  std::string json(const std::string& body) const {
    std::string s = R"({"asset":{"version":"2.0"},)" + body;
    s += fmt::format(R"(,"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}])",
                     bin_.size(), base64(bin_));
    s += R"(,"bufferViews":[)" + join(views_) + "]";
    s += R"(,"accessors":[)" + join(accessors_) + "]}";
    return s;
  }

 private:
  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
    return s;
  }
  std::string bin_;
  std::vector<std::string> views_, accessors_;
};

using Tri3 = std::array<Vec3, 3>;
std::vector<Tri3> triangles(const Scene& s) {
  std::vector<Tri3> t(s.triangle_count());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = {s.vertex(i, 0), s.vertex(i, 1), s.vertex(i, 2)};
  return t;
}

void expect_near(Vec3 a, Vec3 b, double tol, const std::string& what) {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

void expect_tris(const Scene& s, const std::vector<Tri3>& want, double tol = 1e-5) {
  const auto got = triangles(s);
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    for (int c = 0; c < 3; ++c) expect_near(got[i][c], want[i][c], tol, fmt::format("triangle {} corner {}", i, c));
  }
}

std::string user_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no UserError thrown)";
}

const std::vector<float> kUnitTri = {0, 0, 0, 1, 0, 0, 0, 1, 0};

// ---------------------------------------------------------------------------
// glTF.

TEST(Gltf, NestedTransformsAndCamera) {
  TempDir dir;
  Gltf g;
  const int pos = g.positions(kUnitTri);
  // Parent: translation (1,2,3), 90 degrees about z, uniform scale 2; it holds
  // the mesh itself and a child whose matrix scales x by 3 then moves +1 in x.
  // A third node holds an orthographic camera (skipped), a fourth a
  // perspective camera at (0,0,5) turned 90 degrees about y.
  const double h = std::sqrt(0.5);
  const std::string body = fmt::format(
      R"("scene":0,"scenes":[{{"nodes":[0,2,3]}}],)"
      R"("nodes":[{{"translation":[1,2,3],"rotation":[0,0,{h},{h}],"scale":[2,2,2],"mesh":0,"children":[1]}},)"
      R"({{"matrix":[3,0,0,0, 0,1,0,0, 0,0,1,0, 1,0,0,1],"mesh":0}},)"
      R"({{"camera":0}},)"
      R"({{"camera":1,"translation":[0,0,5],"rotation":[0,{h},0,{h}]}}],)"
      R"("cameras":[{{"type":"orthographic","orthographic":{{"xmag":1,"ymag":1,"zfar":10,"znear":0.1}}}},)"
      R"({{"type":"perspective","perspective":{{"yfov":0.7853981633974483,"znear":0.1}}}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}}}}]}}])",
      fmt::arg("h", h), fmt::arg("pos", pos));
  write_file(dir.file("nested.gltf"), g.json(body));
  const Scene s = load_scene(dir.file("nested.gltf"));
  EXPECT_EQ(s.source, "gltf");
  // Parent: p -> (1 - 2y, 2 + 2x, 3 + 2z); child first maps x -> 3x + 1.
  expect_tris(s, {{Vec3{1, 2, 3}, Vec3{1, 4, 3}, Vec3{-1, 2, 3}},
                  {Vec3{1, 4, 3}, Vec3{1, 10, 3}, Vec3{-1, 4, 3}}});
  ASSERT_TRUE(s.camera.has_value());
  expect_near(s.camera->eye, {0, 0, 5}, 1e-5, "eye");
  // -z turned 90 degrees about y looks down -x.
  expect_near(s.camera->target, {-1, 0, 5}, 1e-5, "target");
  expect_near(s.camera->up, {0, 1, 0}, 1e-5, "up");
  EXPECT_NEAR(s.camera->fov_y_deg, 45.0, 1e-4);
  EXPECT_EQ(s.bounds.lo.x, -1.0f);
  EXPECT_EQ(s.bounds.hi.y, 10.0f);
}

TEST(Gltf, IndexTypesStripsFansAndStrides) {
  TempDir dir;
  Gltf g;
  // Four corners of a unit square at z = 0, then the same at z = 1.
  const std::vector<float> quad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const int pos = g.positions(quad);
  const int i8 = g.indices<uint8_t>({0, 1, 2, 0, 2, 3});
  const int i16 = g.indices<uint16_t>({3, 2, 1});
  const int i32 = g.indices<uint32_t>({1, 2, 3});
  // Interleaved positions: 8 bytes before each, stride 20, inside a view that
  // starts after 12 bytes of junk; the accessor skips those 12 and 8 bytes.
  std::string inter(12, '\x7f');
  for (int v = 0; v < 4; ++v) {
    inter += std::string(8, '\x55');
    const float p[3] = {quad[3 * v], quad[3 * v + 1], 1.0f};
    inter += std::string(reinterpret_cast<const char*>(p), 12);
  }
  const int iview = g.view(inter, 20);
  const int ipos = g.accessor(iview, 12 + 8, 5126, 4, "VEC3");
  const int strip = g.indices<uint16_t>({0, 1, 3, 2});  // two triangles of the square
  const int fan = g.indices<uint32_t>({0, 1, 2, 3});
  const std::string body = fmt::format(
      R"("scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],)"
      R"("meshes":[{{"primitives":[)"
      R"({{"attributes":{{"POSITION":{pos}}},"indices":{i8}}},)"
      R"({{"attributes":{{"POSITION":{pos}}},"indices":{i16},"mode":4}},)"
      R"({{"attributes":{{"POSITION":{pos}}},"indices":{i32}}},)"
      R"({{"attributes":{{"POSITION":{ipos}}}}},)"
      R"({{"attributes":{{"POSITION":{ipos}}},"indices":{strip},"mode":5}},)"
      R"({{"attributes":{{"POSITION":{pos}}},"indices":{fan},"mode":6}},)"
      R"({{"attributes":{{"POSITION":{pos}}},"mode":1}})"
      R"(]}}])",
      fmt::arg("pos", pos), fmt::arg("i8", i8), fmt::arg("i16", i16), fmt::arg("i32", i32),
      fmt::arg("ipos", ipos), fmt::arg("strip", strip), fmt::arg("fan", fan));
  write_file(dir.file("kinds.gltf"), g.json(body));
  ::testing::internal::CaptureStderr();
  const Scene s = load_gltf(dir.file("kinds.gltf"));
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_THAT(err, HasSubstr("skipped 1 primitives that are not triangles"));
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{1, 1, 0}, d{0, 1, 0};
  const Vec3 A{0, 0, 1}, B{1, 0, 1}, C{1, 1, 1}, D{0, 1, 1};
  expect_tris(s, {
                     {a, b, c}, {a, c, d},  // u8
                     {d, c, b},             // u16
                     {b, c, d},             // u32
                     {A, B, C},             // no indices, strided: first three vertices
                     {A, B, D}, {B, C, D},  // strip 0 1 3 2: (v0 v1 v2), (v1 v3 v2) in glTF order
                     {b, c, a}, {c, d, a},  // fan: (v1 v2 v0), (v2 v3 v0)
                 },
              0.0);
  // Every triangle of the strip and the fan winds like the first (+z normal).
  const auto tris = triangles(s);
  for (std::size_t i : {4u, 5u, 6u, 7u, 8u}) {
    const Vec3 n = cross(tris[i][1] - tris[i][0], tris[i][2] - tris[i][0]);
    EXPECT_GT(n.z, 0) << "triangle " << i;
  }
}

TEST(Gltf, NoScenesUsesRootNodes) {
  TempDir dir;
  Gltf g;
  const int pos = g.positions(kUnitTri);
  // No "scenes": node 1 is a root, node 0 its child (moved by the parent).
  const std::string body = fmt::format(
      R"("nodes":[{{"mesh":0}},{{"children":[0],"translation":[0,0,7]}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":{}}}}}]}}])",
      pos);
  write_file(dir.file("noscene.gltf"), g.json(body));
  const Scene s = load_gltf(dir.file("noscene.gltf"));
  expect_tris(s, {{Vec3{0, 0, 7}, Vec3{1, 0, 7}, Vec3{0, 1, 7}}}, 0.0);
}

TEST(Gltf, DefaultSceneIsHonoured) {
  TempDir dir;
  Gltf g;
  const int pos = g.positions(kUnitTri);
  const std::string body = fmt::format(
      R"("scene":1,"scenes":[{{"nodes":[0]}},{{"nodes":[1]}}],)"
      R"("nodes":[{{"mesh":0}},{{"mesh":0,"translation":[5,0,0]}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":{}}}}}]}}])",
      pos);
  write_file(dir.file("two.gltf"), g.json(body));
  const Scene s = load_gltf(dir.file("two.gltf"));
  expect_tris(s, {{Vec3{5, 0, 0}, Vec3{6, 0, 0}, Vec3{5, 1, 0}}}, 0.0);
}

std::string one_primitive(Gltf& g, const std::string& prim, const std::string& extra = "") {
  return g.json(extra + R"("scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[)" + prim + "]}]");
}

TEST(Gltf, RefusesBadFiles) {
  TempDir dir;
  {
    Gltf g;
    const int pos = g.positions(kUnitTri);
    const int ix = g.indices<uint16_t>({0, 1, 7});
    write_file(dir.file("range.gltf"),
               one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}},"indices":{}}})", pos, ix)));
    const std::string e = user_error([&] { load_scene(dir.file("range.gltf")); });
    EXPECT_THAT(e, HasSubstr("range.gltf"));
    EXPECT_THAT(e, HasSubstr("primitive 0"));
    EXPECT_THAT(e, HasSubstr("index 7"));
    EXPECT_THAT(e, HasSubstr("out of range"));
  }
  {
    Gltf g;
    const int pos = g.positions(kUnitTri);
    write_file(dir.file("draco.gltf"),
               one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}}}})", pos),
                             R"("extensionsUsed":["KHR_draco_mesh_compression"],)"
                             R"("extensionsRequired":["KHR_draco_mesh_compression"],)"));
    EXPECT_THAT(user_error([&] { load_scene(dir.file("draco.gltf")); }),
                HasSubstr("draco.gltf: requires extension KHR_draco_mesh_compression, which trailsim cannot read"));
  }
  {
    Gltf g;
    const int pos = g.positions(kUnitTri);
    write_file(dir.file("points.gltf"),
               one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}},"mode":0}})", pos)));
    ::testing::internal::CaptureStderr();
    const std::string e = user_error([&] { load_scene(dir.file("points.gltf")); });
    ::testing::internal::GetCapturedStderr();
    EXPECT_THAT(e, HasSubstr("points.gltf: no triangles"));
  }
  {
    Gltf g;
    const int bad = g.accessor(g.view(std::string(36, '\0')), 0, 5123, 6, "VEC3");  // u16 positions
    write_file(dir.file("quantized.gltf"),
               one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}}}})", bad)));
    EXPECT_THAT(user_error([&] { load_scene(dir.file("quantized.gltf")); }),
                HasSubstr("POSITION must be float VEC3"));
  }
  {
    Gltf g;
    const int v = g.view(Gltf::bytes_of(kUnitTri));
    const int past = g.accessor(v, 4, 5126, 3, "VEC3");  // 4 + 36 bytes in a 36-byte view
    write_file(dir.file("past.gltf"),
               one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}}}})", past)));
    EXPECT_THAT(user_error([&] { load_scene(dir.file("past.gltf")); }), HasSubstr("reads past the end"));
  }
  {
    write_file(dir.file("random.glb"), std::string("\x13\x37\xca\xfe some bytes that are not glTF at all", 40));
    const std::string e = user_error([&] { load_scene(dir.file("random.glb")); });
    EXPECT_THAT(e, HasSubstr("random.glb: not a valid glTF file"));
    EXPECT_THAT(e, HasSubstr("Invalid magic"));  // tinygltf's own words
  }
  {
    write_file(dir.file("broken.gltf"), "{ \"asset\": ");
    EXPECT_THAT(user_error([&] { load_scene(dir.file("broken.gltf")); }),
                HasSubstr("broken.gltf: not a valid glTF file"));
  }
}

TEST(Gltf, NonFiniteVerticesAreDroppedAndCounted) {
  TempDir dir;
  Gltf g;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const int pos = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0,     // fine
                               0, 0, 0, nan, 0, 0, 0, 1, 0,   // NaN
                               0, 0, 0, 1, 0, 0, 0, -inf, 0,  // -inf
                               0, 0, 0, 1, 0, 0, 2, 0, 0});   // fine but degenerate (collinear)
  write_file(dir.file("nan.gltf"), one_primitive(g, fmt::format(R"({{"attributes":{{"POSITION":{}}}}})", pos)));
  ::testing::internal::CaptureStderr();
  const Scene s = load_scene(dir.file("nan.gltf"));
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(s.triangle_count(), 2u);
  EXPECT_EQ(s.dropped_nonfinite, 2u);
  EXPECT_EQ(s.degenerate, 1u);
  EXPECT_THAT(err, HasSubstr("nan.gltf: dropped 2 triangles with non-finite vertices"));
  EXPECT_EQ(s.bounds.hi.x, 2.0f);
  EXPECT_EQ(s.bounds.hi.y, 1.0f);
}

TEST(Gltf, SparseAccessorAndMissingBufferView) {
  TempDir dir;
  Gltf g;
  // POSITION without a buffer view (all zeros) with sparse values for
  // vertices 1 and 2.
  const int iv = g.view(Gltf::bytes_of(std::vector<uint8_t>{1, 2, 0, 0}));
  const int vv = g.view(Gltf::bytes_of(std::vector<float>{1, 0, 0, 0, 1, 0}));
  const std::string body = fmt::format(
      R"("scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],)"
      R"("accessors":[{{"componentType":5126,"count":3,"type":"VEC3","sparse":{{"count":2,)"
      R"("indices":{{"bufferView":{},"componentType":5121}},"values":{{"bufferView":{}}}}}}}])",
      iv, vv);
  // Gltf::json appends its own (empty) accessors; write this one by hand.
  std::string text = g.json(body);
  text.replace(text.rfind(R"(,"accessors":[])"), std::string(R"(,"accessors":[])").size(), "");
  write_file(dir.file("sparse.gltf"), text);
  const Scene s = load_gltf(dir.file("sparse.gltf"));
  expect_tris(s, {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0, 1, 0}}}, 0.0);
}

TEST(Gltf, BinaryGlbWrittenByHand) {
  TempDir dir;
  // A .glb: JSON chunk and BIN chunk, one triangle.
  const std::string bin = Gltf::bytes_of(kUnitTri);
  std::string json = fmt::format(
      R"({{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"translation":[0,0,-2]}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],)"
      R"("buffers":[{{"byteLength":{}}}],"bufferViews":[{{"buffer":0,"byteLength":{}}}],)"
      R"("accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}]}})",
      bin.size(), bin.size());
  while (json.size() % 4) json += ' ';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const uint32_t total = 12 + 8 + uint32_t(json.size()) + 8 + uint32_t(bin.size());
  const std::string glb = "glTF" + u32(2) + u32(total) + u32(uint32_t(json.size())) + "JSON" + json +
                          u32(uint32_t(bin.size())) + std::string("BIN\0", 4) + bin;
  write_file(dir.file("tri.GLB"), glb);  // extension in capitals
  const Scene s = load_scene(dir.file("tri.GLB"));
  expect_tris(s, {{Vec3{0, 0, -2}, Vec3{1, 0, -2}, Vec3{0, 1, -2}}}, 0.0);
  // Cut in half: tinygltf's reason comes through.
  write_file(dir.file("half.glb"), glb.substr(0, glb.size() / 2));
  EXPECT_THAT(user_error([&] { load_scene(dir.file("half.glb")); }), HasSubstr("half.glb: not a valid glTF file"));
}

// A Draco-compressed primitive as encoders write it: its accessors have no
// buffer view (the data is in the extension's compressed view). tinygltf
// refuses that while it parses ("accessor[0] invalid bufferView"), so the
// required extension must be found first, in a .gltf and in a .glb.
TEST(Gltf, DracoRequiredIsRefusedBeforeBufferValidation) {
  TempDir dir;
  const std::string compressed(16, '\x5a');  // stands for Draco bytes: never decoded
  const std::string json_of = fmt::format(
      R"({{"asset":{{"version":"2.0"}},)"
      R"("extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"],)"
      R"("scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],)"
      R"("meshes":[{{"primitives":[{{"attributes":{{"POSITION":1}},"indices":0,)"
      R"("extensions":{{"KHR_draco_mesh_compression":{{"bufferView":0,"attributes":{{"POSITION":0}}}}}}}}]}}],)"
      R"("accessors":[{{"componentType":5123,"count":3,"type":"SCALAR"}},)"
      R"({{"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],)"
      R"("bufferViews":[{{"buffer":0,"byteLength":{}}}],"buffers":[{{"byteLength":{}%URI%}}]}})",
      compressed.size(), compressed.size());
  const std::string want = "requires extension KHR_draco_mesh_compression, which trailsim cannot read";
  // .gltf with the buffer inline.
  std::string gltf = json_of;
  gltf.replace(gltf.find("%URI%"), 5, R"(,"uri":"data:application/octet-stream;base64,)" + base64(compressed) + "\"");
  write_file(dir.file("draco.gltf"), gltf);
  EXPECT_THAT(user_error([&] { load_scene(dir.file("draco.gltf")); }), HasSubstr("draco.gltf: " + want));
  // The same without the extension lists: tinygltf's own refusal, which the
  // check above has to come before.
  std::string plain = gltf;
  plain.erase(plain.find(R"("extensionsUsed")"),
              plain.find(R"("scenes")") - plain.find(R"("extensionsUsed")"));
  write_file(dir.file("plain.gltf"), plain);
  EXPECT_THAT(user_error([&] { load_scene(dir.file("plain.gltf")); }), HasSubstr("invalid bufferView"));
  // .glb: JSON chunk and BIN chunk.
  std::string json = json_of;
  json.replace(json.find("%URI%"), 5, "");
  while (json.size() % 4) json += ' ';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const uint32_t total = 12 + 8 + uint32_t(json.size()) + 8 + uint32_t(compressed.size());
  write_file(dir.file("draco.glb"), "glTF" + u32(2) + u32(total) + u32(uint32_t(json.size())) + "JSON" + json +
                                        u32(uint32_t(compressed.size())) + std::string("BIN\0", 4) + compressed);
  EXPECT_THAT(user_error([&] { load_scene(dir.file("draco.glb")); }), HasSubstr("draco.glb: " + want));
}

// ---------------------------------------------------------------------------
// Files in general.

TEST(Files, RefusedWithTheirReason) {
  TempDir dir;
  EXPECT_THAT(user_error([&] { load_scene(dir.file("missing.glb")); }), HasSubstr("missing.glb: no such file"));
  EXPECT_THAT(user_error([&] { load_scene(dir.file("missing.obj")); }), HasSubstr("missing.obj: no such file"));
  fs::create_directories(dir.file("x.glb"));
  EXPECT_THAT(user_error([&] { load_scene(dir.file("x.glb")); }), HasSubstr("x.glb: cannot read: is a directory"));
  write_file(dir.file("mesh.ply"), "ply\n");
  const std::string e = user_error([&] { load_scene(dir.file("mesh.ply")); });
  EXPECT_THAT(e, HasSubstr("unknown scene file extension '.ply'"));
  EXPECT_THAT(e, HasSubstr(".gltf, .glb, .obj"));
}

// ---------------------------------------------------------------------------
// OBJ.

TEST(Obj, PolygonsAreFannedAndNegativeIndicesWork) {
  TempDir dir;
  write_file(dir.file("poly.obj"),
             "# a quad, then a pentagon given with relative indices, in a second object\n"
             "mtllib missing.mtl\n"
             "o quad\n"
             "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
             "vt 0 0\nvn 0 0 1\n"
             "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
             "o pentagon\n"
             "v 0 0 1\nv 1 0 1\nv 2 1 1\nv 1 2 1\nv 0 1 1\n"
             "f -5 -4 -3 -2 -1\n"
             "l 1 2\n");
  const Scene s = load_scene(dir.file("poly.obj"));
  EXPECT_EQ(s.source, "obj");
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{1, 1, 0}, d{0, 1, 0};
  const Vec3 p0{0, 0, 1}, p1{1, 0, 1}, p2{2, 1, 1}, p3{1, 2, 1}, p4{0, 1, 1};
  expect_tris(s, {{a, b, c}, {a, c, d}, {p0, p1, p2}, {p0, p2, p3}, {p0, p3, p4}}, 0.0);
}

TEST(Obj, RefusesBadFiles) {
  TempDir dir;
  write_file(dir.file("empty.obj"), "# nothing\n");
  EXPECT_THAT(user_error([&] { load_scene(dir.file("empty.obj")); }), HasSubstr("empty.obj: no triangles"));
  write_file(dir.file("zero.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n");
  EXPECT_THAT(user_error([&] { load_scene(dir.file("zero.obj")); }), HasSubstr("zero.obj: not a valid OBJ file"));
  write_file(dir.file("range.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  EXPECT_THAT(user_error([&] { load_scene(dir.file("range.obj")); }), HasSubstr("vertex index 9 out of range"));
  write_file(dir.file("neg.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
  EXPECT_THAT(user_error([&] { load_scene(dir.file("neg.obj")); }), HasSubstr("out of range"));
}

// ---------------------------------------------------------------------------
// The scene library beside the checkout.

struct Expected {
  const char* file;
  std::size_t triangles;
  Vec3 lo, hi;
  std::size_t degenerate;
};

// From ../shared/scenes/README.md.
const Expected kLibrary[] = {
    {"bunny.glb", 69451, {-0.09469f, 0.032987f, -0.061874f}, {0.061009f, 0.187321f, 0.0588f}, 0},
    {"bunny.obj", 69451, {-0.09469f, 0.032987f, -0.061874f}, {0.061009f, 0.187321f, 0.0588f}, 0},
    {"armadillo.glb", 86482, {-0.435275f, -0.573402f, -0.379481f}, {0.403342f, 0.426549f, 0.38333f}, 0},
    {"buddha.glb", 100000, {-0.460955f, -1.002223f, -0.323877f}, {0.35222f, 0.9775f, 0.490175f}, 0},
    {"dragon.glb", 871414, {-0.108324f, 0.0527295f, -0.0504143f}, {0.0965662f, 0.197173f, 0.0412075f}, 108},
    {"dragon_res2.glb", 202520, {-0.108188f, 0.0527392f, -0.0503454f}, {0.0964062f, 0.197139f, 0.0411367f}, 0},
    {"conference.glb", 331179, {-1020.13f, -2.7924f, -1055.66f}, {1685.81f, 650.293f, 668.489f}, 53627},
    {"sponza.glb", 66454, {-17.40276f, -0.906689f, -7.798512f}, {17.41724f, 15.653312f, 7.801489f}, 1},
};

TEST(Library, EveryFileLoadsAsItsReadmeSays) {
  TS_REQUIRE_SHARED_SCENES();
  for (const Expected& e : kLibrary) {
    SCOPED_TRACE(e.file);
    const auto t0 = std::chrono::steady_clock::now();
    const Scene s = load_scene(test::shared_scene(e.file));
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  %-16s %7zu triangles, %4zu degenerate, loaded in %.3f s\n", e.file, s.triangle_count(),
                s.degenerate, secs);
    EXPECT_EQ(s.triangle_count(), e.triangles);
    EXPECT_EQ(s.dropped_nonfinite, 0u);
    EXPECT_EQ(s.degenerate, e.degenerate);
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(s.bounds.lo[a], e.lo[a], 1e-5 * std::fabs(e.lo[a])) << "axis " << a;
      EXPECT_NEAR(s.bounds.hi[a], e.hi[a], 1e-5 * std::fabs(e.hi[a])) << "axis " << a;
    }
    if (std::string(e.file) == "dragon.glb") {
      EXPECT_LT(secs, 5.0) << "dragon.glb should load in well under a second";
    }
  }
}

TEST(Library, ObjAndGlbOfTheBunnyAgree) {
  TS_REQUIRE_SHARED_SCENES();
  const Scene glb = load_scene(test::shared_scene("bunny.glb"));
  const Scene obj = load_scene(test::shared_scene("bunny.obj"));
  ASSERT_EQ(glb.positions.size(), obj.positions.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < glb.positions.size(); ++i) {
    const Vec3 a = glb.positions[i], b = obj.positions[i];
    if (std::fabs(a.x - b.x) > 1e-6f || std::fabs(a.y - b.y) > 1e-6f || std::fabs(a.z - b.z) > 1e-6f) ++differ;
  }
  EXPECT_EQ(differ, 0u);
}

TEST(Library, TruncatedGlbIsRefused) {
  TS_REQUIRE_SHARED_SCENES();
  TempDir dir;
  std::ifstream in(test::shared_scene("bunny.glb"), std::ios::binary);
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  write_file(dir.file("half_bunny.glb"), all.substr(0, all.size() / 2));
  const std::string e = user_error([&] { load_scene(dir.file("half_bunny.glb")); });
  EXPECT_THAT(e, HasSubstr("half_bunny.glb: not a valid glTF file"));
  EXPECT_THAT(e, HasSubstr("Invalid glTF binary"));  // tinygltf's words
}

// ---------------------------------------------------------------------------
// Procedural scenes.

TEST(Procedural, NamesAndErrors) {
  const auto names = procedural_scene_names();
  EXPECT_EQ(names, (std::vector<std::string>{"default", "hairball", "deep", "grid", "tetra", "plates"}));
  const std::string e = user_error([] { load_scene("nosuchscene"); });
  EXPECT_THAT(e, HasSubstr("nosuchscene"));
  EXPECT_THAT(e, HasSubstr("not a procedural scene"));
  EXPECT_THAT(e, HasSubstr("default, hairball, deep, grid, tetra, plates"));
  EXPECT_THAT(user_error([] { load_scene("grid:n=abc"); }), HasSubstr("parameter 'n' must be an integer"));
  EXPECT_THAT(user_error([] { load_scene("grid:n=0"); }), HasSubstr("parameter 'n'"));
  EXPECT_THAT(user_error([] { load_scene("grid:m=3"); }), HasSubstr("unknown parameter 'm' for scene 'grid'"));
  EXPECT_THAT(user_error([] { load_scene("grid:n=4,n=5"); }), HasSubstr("'n' given twice"));
  EXPECT_THAT(user_error([] { load_scene("grid:n"); }), HasSubstr("'n' is not key=value"));
  EXPECT_THAT(user_error([] { load_scene("deep:levels=0"); }), HasSubstr("parameter 'levels'"));
  EXPECT_THAT(user_error([] { load_scene("deep:levels=500"); }), HasSubstr("parameter 'levels'"));
  EXPECT_THAT(user_error([] { load_scene("tetra:scale=-1"); }), HasSubstr("parameter 'scale'"));
  EXPECT_THAT(user_error([] { load_scene("tetra:scale=nan"); }), HasSubstr("parameter 'scale'"));
  EXPECT_THAT(user_error([] { load_scene("hairball:seed=-3"); }), HasSubstr("parameter 'seed'"));
  EXPECT_THAT(user_error([] { load_scene("deep:levels=120,scale=1e9"); }), HasSubstr("outside 1e-18..1e16"));
  EXPECT_THAT(user_error([] { load_scene(""); }), HasSubstr("no scene given"));
}

TEST(Procedural, CountsNamesAndCameras) {
  const Scene d = load_scene("default");
  EXPECT_GE(d.triangle_count(), 100000u);
  EXPECT_LE(d.triangle_count(), 200000u);
  EXPECT_EQ(d.name, "default");
  EXPECT_EQ(d.source, "procedural");
  EXPECT_TRUE(d.camera.has_value());
  EXPECT_EQ(d.dropped_nonfinite, 0u);
  EXPECT_EQ(d.degenerate, 0u);
  EXPECT_EQ(load_scene("hairball").triangle_count(), 1024u * 8 * 6 * 2);
  EXPECT_EQ(load_scene("hairball:tubes=10,segments=3,sides=4").triangle_count(), 10u * 3 * 4 * 2);
  EXPECT_EQ(load_scene("grid").triangle_count(), 2u * 256 * 256);
  EXPECT_EQ(load_scene("grid:n=3").triangle_count(), 18u);
  EXPECT_EQ(load_scene("tetra").triangle_count(), 4u);
  EXPECT_EQ(load_scene("tetra:subdiv=3").triangle_count(), 4u * 64);
  const Scene g = load_scene("grid:n=4,scale=2");
  EXPECT_EQ(g.name, "grid:n=4,scale=2");
  EXPECT_FLOAT_EQ(g.bounds.hi.x, 2 * 3.75f / 4);
  for (const char* spec : {"hairball", "deep", "grid", "tetra"}) {
    const Scene s = load_scene(spec);
    EXPECT_TRUE(s.camera.has_value()) << spec;
    EXPECT_EQ(s.degenerate, 0u) << spec;
  }
}

bool same_bytes(const Scene& a, const Scene& b) {
  return a.positions.size() == b.positions.size() &&
         std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(Vec3)) == 0;
}

TEST(Procedural, DeterministicAndSeeded) {
  for (const char* spec : {"default", "hairball", "deep", "grid:n=64", "tetra:subdiv=2,seed=5",
                           "default:seed=7,scale=1e-6", "hairball:seed=3,scale=1e6", "plates",
                           "plates:dup=1,overlap=1,seed=4"}) {
    EXPECT_TRUE(same_bytes(make_procedural(spec), make_procedural(spec))) << spec;
  }
  EXPECT_FALSE(same_bytes(make_procedural("default:seed=1"), make_procedural("default:seed=2")));
  EXPECT_FALSE(same_bytes(make_procedural("hairball:seed=1"), make_procedural("hairball:seed=2")));
  EXPECT_FALSE(same_bytes(make_procedural("tetra:seed=1"), make_procedural("tetra:seed=2")));
  EXPECT_FALSE(same_bytes(make_procedural("plates:seed=1"), make_procedural("plates:seed=2")));
}

// Fixed for all time: a change here means the scenes (and every trace and
// result recorded on them) changed. Same on GCC and Clang, -O0 and -O3.
TEST(Procedural, FingerprintsAreStable) {
  const std::pair<const char*, uint64_t> want[] = {
      {"default", 0xaadc40c003302677ull},
      {"hairball", 0x7621f60408957bd1ull},
      {"deep", 0x3ffdd42ff9209568ull},
      {"grid", 0xee33da26879cee83ull},
      {"tetra:subdiv=3,seed=4", 0x29062f1262c80106ull},
      {"default:seed=9,scale=1e-6", 0xae89285626c4affbull},
      {"plates", 0x033a167188b4a637ull},
      {"plates:dup=1,overlap=1", 0xc8e61b6141feab83ull},
  };
  for (const auto& [spec, hash] : want) {
    const Scene s = make_procedural(spec);
    EXPECT_EQ(fnv1a(s.positions.data(), s.positions.size() * sizeof(Vec3)), hash) << spec;
  }
}

TEST(Procedural, ScaleIsUniform) {
  for (const char* name : {"default", "hairball", "deep", "grid", "tetra", "plates"}) {
    const Scene one = make_procedural(name);
    for (double sc : {1e-6, 1e6}) {
      const Scene s = make_procedural(fmt::format("{}:scale={}", name, sc));
      ASSERT_EQ(s.triangle_count(), one.triangle_count()) << name;
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(s.bounds.hi[a], one.bounds.hi[a] * sc, 1e-6 * std::fabs(one.bounds.hi[a] * sc) + 1e-30) << name;
        EXPECT_NEAR(s.bounds.lo[a], one.bounds.lo[a] * sc, 1e-6 * std::fabs(one.bounds.lo[a] * sc) + 1e-30) << name;
      }
    }
  }
}

TEST(Procedural, DeterministicTrigonometry) {
  for (double x = -20; x <= 20; x += 0.01) {
    EXPECT_NEAR(procedural::det_sin(x), std::sin(x), 1e-15) << x;
    EXPECT_NEAR(procedural::det_cos(x), std::cos(x), 1e-15) << x;
  }
  procedural::Rng r(42);
  for (int i = 0; i < 1000; ++i) {
    const double u = r.uniform();
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
  // The generator's first outputs are fixed for all time (splitmix64 of 0).
  procedural::Rng z(0);
  EXPECT_EQ(z.next(), 0xE220A8397B1DCDAFull);
}

/// Every undirected edge of a closed mesh is used by exactly two triangles,
/// once in each direction, with bit-identical end points.
void expect_watertight(const Scene& s) {
  using Key = std::array<uint32_t, 3>;
  auto key = [](Vec3 v) {
    Key k;
    std::memcpy(k.data(), &v, sizeof(v));
    return k;
  };
  std::map<std::pair<Key, Key>, int> directed;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    for (int c = 0; c < 3; ++c) ++directed[{key(s.vertex(t, c)), key(s.vertex(t, (c + 1) % 3))}];
  }
  for (const auto& [edge, n] : directed) {
    EXPECT_EQ(n, 1) << "directed edge used " << n << " times";
    const auto it = directed.find({edge.second, edge.first});
    EXPECT_TRUE(it != directed.end() && it->second == 1) << "edge without its opposite";
  }
}

TEST(Procedural, TetraIsWatertight) {
  for (const char* spec : {"tetra", "tetra:subdiv=1", "tetra:subdiv=4,seed=9", "tetra:subdiv=2,scale=1e-6"}) {
    SCOPED_TRACE(spec);
    const Scene s = load_scene(spec);
    expect_watertight(s);
    // Outward winding: the normal points away from the centre.
    for (std::size_t t = 0; t < s.triangle_count(); ++t) {
      const Vec3 a = s.vertex(t, 0), b = s.vertex(t, 1), c = s.vertex(t, 2);
      EXPECT_GT(dot(cross(b - a, c - a), a + b + c), 0.0f);
    }
  }
}

// The plates of CAD parts: every triangle lies in a plane x = const or
// z = const (copies are turned by quarter turns about y), rims meet in
// T-junctions, dup=1 doubles every triangle bit for bit, overlap=1 adds
// coplanar partners, and the camera is far away.
TEST(Procedural, PlatesAreFlatAxisAlignedAndOverlapAsAsked) {
  const Scene s = load_scene("plates");
  ASSERT_GT(s.triangle_count(), 1000u);
  EXPECT_EQ(s.degenerate, 0u);
  std::size_t in_x = 0, in_z = 0;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    const Vec3 a = s.vertex(t, 0), b = s.vertex(t, 1), c = s.vertex(t, 2);
    const bool x = a.x == b.x && b.x == c.x, z = a.z == b.z && b.z == c.z;
    EXPECT_TRUE(x || z) << "triangle " << t << " is in no plane x = const or z = const";
    in_x += x;
    in_z += z;
  }
  EXPECT_GT(in_x, 0u);
  EXPECT_GT(in_z, 0u);
  // T-junctions: some vertex lies strictly inside another triangle's edge.
  std::set<std::array<float, 3>> corners;
  for (const Vec3& v : s.positions) corners.insert({v.x, v.y, v.z});
  int t_junctions = 0;
  for (std::size_t t = 0; t < s.triangle_count() && t_junctions == 0; ++t)
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = s.vertex(t, k), b = s.vertex(t, (k + 1) % 3);
      const Vec3 mid = (a + b) * 0.5f;  // exact for these coordinates (sums of halves and thirds of small integers)
      if (a.x == b.x && a.x == mid.x && corners.count({mid.x, mid.y, mid.z}) &&
          !(mid.y == a.y && mid.z == a.z) && !(mid.y == b.y && mid.z == b.z))
        ++t_junctions;
    }
  EXPECT_GT(t_junctions, 0);
  const Scene d = load_scene("plates:dup=1");
  ASSERT_EQ(d.triangle_count(), 2 * s.triangle_count());
  std::map<std::array<float, 9>, int> copies;
  for (std::size_t t = 0; t < d.triangle_count(); ++t) {
    std::array<float, 9> k;
    for (int c = 0; c < 3; ++c) {
      k[3 * c] = d.vertex(t, c).x;
      k[3 * c + 1] = d.vertex(t, c).y;
      k[3 * c + 2] = d.vertex(t, c).z;
    }
    ++copies[k];
  }
  for (const auto& [k, n] : copies) EXPECT_EQ(n % 2, 0);
  EXPECT_GT(load_scene("plates:overlap=1").triangle_count(), s.triangle_count());
  ASSERT_TRUE(s.camera.has_value());
  EXPECT_GT(length(s.camera->eye - s.bounds.center()), 20.0f * 0.5f * length(s.bounds.extent()));
  EXPECT_THAT(user_error([] { load_scene("plates:dup=2"); }), HasSubstr("parameter 'dup'"));
}

TEST(Procedural, DeepChainHasOneObjectPerLevel) {
  EXPECT_GE(procedural::deep_object_counts().size(), 121u);
  for (const char* spec : {"deep:levels=1", "deep:levels=2", "deep:levels=10", "deep:levels=63", "deep:levels=64",
                           "deep", "deep:scale=1e-6", "deep:scale=1e6", "deep:levels=100"}) {
    SCOPED_TRACE(spec);
    const Scene s = load_scene(spec);
    const Bvh b = build_bvh(s, BuildOptions{});
    const int levels = std::string(spec).find("levels=") == std::string::npos
                           ? 70
                           : std::stoi(std::string(spec).substr(std::string(spec).find("levels=") + 7));
    std::printf("  %-20s %7zu triangles, BVH depth %u\n", spec, s.triangle_count(), b.depth);
    EXPECT_GE(b.depth, uint32_t(levels));
  }
}

TEST(Procedural, BvhDepthOfTheOthers) {
  for (const char* spec : {"default", "hairball", "grid"}) {
    const Scene s = load_scene(spec);
    const Bvh b = build_bvh(s, BuildOptions{});
    std::printf("  %-10s %7zu triangles, BVH depth %u\n", spec, s.triangle_count(), b.depth);
    EXPECT_GE(b.depth, 10u) << spec;
    EXPECT_LE(b.depth, 48u) << spec;
  }
}

}  // namespace
}  // namespace ts
