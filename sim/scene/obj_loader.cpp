// Wavefront OBJ through tinyobjloader: the faces of every shape, polygons
// fanned into triangles here (tinyobjloader's own triangulation splits quads
// along the shorter diagonal, which is not a fan). Materials are not read.
#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "scene/scene.h"

namespace ts {
namespace {

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '.')) {
    s.pop_back();
  }
  return s;
}

}  // namespace

Scene load_obj(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw UserError(fmt::format("{}: no such file", path));
  if (fs::is_directory(st)) throw UserError(fmt::format("{}: cannot read: is a directory", path));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));

  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  // No material reader: mtllib lines are ignored. triangulate = false: we fan.
  const bool ok = tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &in,
                                   /*readMatFn=*/nullptr, /*triangulate=*/false,
                                   /*default_vcols_fallback=*/false);
  if (!ok) {
    throw UserError(fmt::format("{}: not a valid OBJ file: {}", path,
                                err.empty() ? std::string("tinyobjloader gave no reason") : trim(err)));
  }
  if (in.bad()) throw UserError(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));

  Scene scene;
  scene.name = path;
  scene.source = "obj";
  const std::vector<float>& v = attrib.vertices;
  const long long nv = static_cast<long long>(v.size() / 3);
  auto vertex = [&](const tinyobj::index_t& ix, std::size_t face, const tinyobj::shape_t& shape) {
    if (ix.vertex_index < 0 || ix.vertex_index >= nv) {
      // tinyobjloader has already turned relative (negative) indices into
      // absolute ones; show the 1-based index OBJ uses.
      throw UserError(fmt::format("{}: face {} of shape '{}': vertex index {} out of range ({} vertices)",
                                  path, face + 1, shape.name, ix.vertex_index + 1, nv));
    }
    const float* p = &v[3 * std::size_t(ix.vertex_index)];
    return Vec3{p[0], p[1], p[2]};
  };

  std::size_t total = 0;
  for (const tinyobj::shape_t& shape : shapes) {
    for (unsigned char n : shape.mesh.num_face_vertices) total += n >= 3 ? n - 2 : 0;
  }
  scene.positions.reserve(3 * total);
  for (const tinyobj::shape_t& shape : shapes) {
    const auto& idx = shape.mesh.indices;
    const auto& counts = shape.mesh.num_face_vertices;
    std::size_t sum = 0;
    for (unsigned char n : counts) sum += n;
    if (sum != idx.size()) {
      // num_face_vertices is a byte: a face of 256 or more corners wraps.
      throw UserError(fmt::format("{}: shape '{}' has a face with more than 255 corners", path,
                                  shape.name));
    }
    std::size_t offset = 0;
    for (std::size_t f = 0; f < counts.size(); ++f) {
      const std::size_t n = counts[f];
      if (n >= 3) {
        const Vec3 a = vertex(idx[offset], f, shape);
        Vec3 b = vertex(idx[offset + 1], f, shape);
        for (std::size_t k = 2; k < n; ++k) {
          const Vec3 c = vertex(idx[offset + k], f, shape);
          scene.positions.push_back(a);
          scene.positions.push_back(b);
          scene.positions.push_back(c);
          b = c;
        }
      }
      offset += n;
    }
  }
  finalize_scene(scene);
  return scene;
}

}  // namespace ts
