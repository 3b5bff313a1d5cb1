// glTF 2.0 (.gltf and .glb) through tinygltf: every triangle primitive of the
// default scene's node hierarchy, in world space, plus the first perspective
// camera.
#include <fmt/format.h>
#include <tiny_gltf.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "scene/scene.h"

namespace ts {
namespace {

using glm::dmat4;

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

/// Throws UserError unless PATH is a regular file we can open for reading.
/// Returns true when it starts with the binary glTF magic "glTF".
bool check_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw UserError(fmt::format("{}: no such file", path));
  if (fs::is_directory(st)) throw UserError(fmt::format("{}: cannot read: is a directory", path));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));
  char magic[4] = {0, 0, 0, 0};
  in.read(magic, 4);
  return in.gcount() == 4 && std::memcmp(magic, "glTF", 4) == 0;
}

/// trailsim reads core glTF only; a required extension (Draco or meshopt
/// compression, quantized positions, ...) means data we would misread.
void refuse_required_extensions(const std::string& path, const std::vector<std::string>& req) {
  if (req.empty()) return;
  std::string list;
  for (const std::string& e : req) list += (list.empty() ? "" : ", ") + e;
  throw UserError(fmt::format("{}: requires extension{} {}, which trailsim cannot read", path, req.size() > 1 ? "s" : "",
                              list));
}

/// Reads the glTF JSON (the whole .gltf, or a .glb's first chunk) for its
/// extensionsRequired and refuses the file if it has any. tinygltf validates
/// accessors and buffer views while it parses, and a Draco primitive's
/// accessors have no buffer view: it would fail first, with "accessor[0]
/// invalid bufferView", which names the symptom, not the extension. Anything
/// this cannot read (a short file, bad JSON) is left to tinygltf's messages.
void precheck_required_extensions(const std::string& path, bool binary) {
  std::ifstream in(path, std::ios::binary);
  std::string text;
  if (binary) {
    // Header: magic, version, length (u32 each); chunk 0: length, type "JSON", data.
    unsigned char h[20];
    if (!in.read(reinterpret_cast<char*>(h), sizeof h)) return;
    const uint32_t len = uint32_t(h[12]) | uint32_t(h[13]) << 8 | uint32_t(h[14]) << 16 | uint32_t(h[15]) << 24;
    if (std::memcmp(h + 16, "JSON", 4) != 0 || len > (1u << 30)) return;
    text.resize(len);
    if (!in.read(text.data(), len)) return;
  } else {
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return;
  const auto it = j.find("extensionsRequired");
  if (it == j.end() || !it->is_array()) return;
  std::vector<std::string> req;
  for (const auto& e : *it)
    if (e.is_string()) req.push_back(e.get<std::string>());
  refuse_required_extensions(path, req);
}

/// Images are of no use to a traversal simulator: skip decoding them.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

dmat4 local_matrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());  // column-major
  dmat4 m(1.0);
  if (node.translation.size() == 3) {
    m = glm::translate(m, glm::dvec3(node.translation[0], node.translation[1], node.translation[2]));
  }
  if (node.rotation.size() == 4) {
    // glTF stores (x, y, z, w); glm's constructor takes (w, x, y, z).
    const glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    m = m * glm::mat4_cast(q);
  }
  if (node.scale.size() == 3) {
    m = glm::scale(m, glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
  }
  return m;
}

bool is_identity(const dmat4& m) { return m == dmat4(1.0); }

class GltfReader {
 public:
  GltfReader(const std::string& path, const tinygltf::Model& model, Scene& scene)
      : path_(path), model_(model), scene_(scene) {}

  void run() {
    refuse_required_extensions(path_, model_.extensionsRequired);
    std::vector<int> roots;
    if (!model_.scenes.empty()) {
      int s = model_.defaultScene;
      if (s < 0) s = 0;
      if (s >= int(model_.scenes.size())) {
        throw UserError(fmt::format("{}: default scene {} does not exist ({} scenes)", path_, s,
                                    model_.scenes.size()));
      }
      roots = model_.scenes[s].nodes;
    } else {
      // No scene: every node that is nobody's child is a root.
      std::vector<char> is_child(model_.nodes.size(), 0);
      for (const tinygltf::Node& n : model_.nodes) {
        for (int c : n.children) {
          if (c >= 0 && c < int(model_.nodes.size())) is_child[c] = 1;
        }
      }
      for (int i = 0; i < int(model_.nodes.size()); ++i) {
        if (!is_child[i]) roots.push_back(i);
      }
      if (model_.nodes.empty()) {
        // No nodes either: the meshes as they are.
        for (int m = 0; m < int(model_.meshes.size()); ++m) add_mesh(m, dmat4(1.0));
      }
    }
    on_path_.assign(model_.nodes.size(), 0);
    for (int r : roots) visit(r, dmat4(1.0));
    if (skipped_primitives_ > 0) {
      std::fprintf(stderr, "%s: skipped %zu primitives that are not triangles (points or lines)\n",
                   path_.c_str(), skipped_primitives_);
    }
    if (skipped_no_position_ > 0) {
      std::fprintf(stderr, "%s: skipped %zu primitives without POSITION\n", path_.c_str(),
                   skipped_no_position_);
    }
    if (leftover_indices_ > 0) {
      std::fprintf(stderr, "%s: ignored %zu trailing indices that make no whole triangle\n",
                   path_.c_str(), leftover_indices_);
    }
  }

 private:
  void visit(int node_index, const dmat4& parent) {
    if (node_index < 0 || node_index >= int(model_.nodes.size())) {
      throw UserError(fmt::format("{}: node {} does not exist ({} nodes)", path_, node_index,
                                  model_.nodes.size()));
    }
    if (on_path_[node_index]) {
      throw UserError(fmt::format("{}: node {} is its own ancestor (a cycle in the hierarchy)",
                                  path_, node_index));
    }
    on_path_[node_index] = 1;
    const tinygltf::Node& node = model_.nodes[node_index];
    const dmat4 world = parent * local_matrix(node);
    if (node.camera >= 0 && !scene_.camera) take_camera(node.camera, world);
    if (node.mesh >= 0) add_mesh(node.mesh, world);
    for (int c : node.children) visit(c, world);
    on_path_[node_index] = 0;
  }

  void take_camera(int index, const dmat4& world) {
    if (index >= int(model_.cameras.size())) {
      throw UserError(fmt::format("{}: camera {} does not exist ({} cameras)", path_, index,
                                  model_.cameras.size()));
    }
    const tinygltf::Camera& cam = model_.cameras[index];
    if (cam.type != "perspective") return;
    const glm::dvec4 eye = world * glm::dvec4(0, 0, 0, 1);
    glm::dvec3 dir(world * glm::dvec4(0, 0, -1, 0));
    glm::dvec3 up(world * glm::dvec4(0, 1, 0, 0));
    const double dlen = glm::length(dir), ulen = glm::length(up);
    if (!(dlen > 0) || !(ulen > 0)) return;  // a degenerate transform: no usable view
    dir /= dlen;
    up /= ulen;
    Camera c;
    c.eye = {float(eye.x), float(eye.y), float(eye.z)};
    c.target = {float(eye.x + dir.x), float(eye.y + dir.y), float(eye.z + dir.z)};
    c.up = {float(up.x), float(up.y), float(up.z)};
    c.fov_y_deg = float(cam.perspective.yfov * (180.0 / 3.14159265358979323846));
    scene_.camera = c;
  }

  std::string prim_name(int mesh, int prim) const {
    const std::string& name = model_.meshes[mesh].name;
    if (name.empty()) return fmt::format("mesh {} primitive {}", mesh, prim);
    return fmt::format("mesh {} ('{}') primitive {}", mesh, name, prim);
  }

  /// Bytes of accessor ACC's elements: base pointer and stride, checked to lie
  /// inside its buffer view and buffer. Accessors without a buffer view or
  /// with sparse substitution are materialised into SCRATCH first.
  const uint8_t* accessor_data(int acc_index, std::size_t elem_size, std::size_t& stride,
                               std::vector<uint8_t>& scratch, const std::string& what) const {
    const tinygltf::Accessor& acc = model_.accessors[acc_index];
    const std::size_t count = acc.count;
    const uint8_t* base = nullptr;
    stride = elem_size;
    if (acc.bufferView >= 0) {
      if (acc.bufferView >= int(model_.bufferViews.size())) {
        throw UserError(fmt::format("{}: {}: accessor {} uses buffer view {}, which does not exist",
                                    path_, what, acc_index, acc.bufferView));
      }
      const tinygltf::BufferView& bv = model_.bufferViews[acc.bufferView];
      if (bv.buffer < 0 || bv.buffer >= int(model_.buffers.size())) {
        throw UserError(fmt::format("{}: {}: buffer view {} uses buffer {}, which does not exist",
                                    path_, what, acc.bufferView, bv.buffer));
      }
      const tinygltf::Buffer& buf = model_.buffers[bv.buffer];
      if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset) {
        throw UserError(fmt::format(
            "{}: {}: buffer view {} (bytes {}..{}) lies outside buffer {} ({} bytes)", path_, what,
            acc.bufferView, bv.byteOffset, bv.byteOffset + bv.byteLength, bv.buffer,
            buf.data.size()));
      }
      if (bv.byteStride != 0) stride = bv.byteStride;
      if (stride < elem_size) {
        throw UserError(fmt::format("{}: {}: buffer view {} has byteStride {} < element size {}",
                                    path_, what, acc.bufferView, stride, elem_size));
      }
      if (count > 0) {
        const std::size_t need = acc.byteOffset + (count - 1) * stride + elem_size;
        if (acc.byteOffset > bv.byteLength || (count - 1) > bv.byteLength / stride ||
            need > bv.byteLength) {
          throw UserError(fmt::format(
              "{}: {}: accessor {} ({} elements of {} bytes, stride {}, offset {}) reads past the "
              "end of buffer view {} ({} bytes)",
              path_, what, acc_index, count, elem_size, stride, acc.byteOffset, acc.bufferView,
              bv.byteLength));
        }
      }
      base = buf.data.data() + bv.byteOffset + acc.byteOffset;
    }
    if (acc.bufferView < 0 || acc.sparse.isSparse) {
      // Spec: no buffer view means all zeros; sparse values then replace some.
      scratch.assign(count * elem_size, 0);
      if (base != nullptr) {
        for (std::size_t i = 0; i < count; ++i) {
          std::memcpy(&scratch[i * elem_size], base + i * stride, elem_size);
        }
      }
      if (acc.sparse.isSparse) apply_sparse(acc, elem_size, scratch, what);
      stride = elem_size;
      base = scratch.data();
    }
    return base;
  }

  /// Returns the bytes of buffer view BV from BYTE_OFFSET on, checking that
  /// BYTES of them exist.
  const uint8_t* view_bytes(int bv_index, std::size_t byte_offset, std::size_t bytes,
                            const std::string& what) const {
    if (bv_index < 0 || bv_index >= int(model_.bufferViews.size())) {
      throw UserError(fmt::format("{}: {}: sparse accessor uses buffer view {}, which does not exist",
                                  path_, what, bv_index));
    }
    const tinygltf::BufferView& bv = model_.bufferViews[bv_index];
    if (bv.buffer < 0 || bv.buffer >= int(model_.buffers.size())) {
      throw UserError(fmt::format("{}: {}: buffer view {} uses buffer {}, which does not exist",
                                  path_, what, bv_index, bv.buffer));
    }
    const tinygltf::Buffer& buf = model_.buffers[bv.buffer];
    if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset ||
        byte_offset > bv.byteLength || bytes > bv.byteLength - byte_offset) {
      throw UserError(fmt::format("{}: {}: sparse data lies outside buffer view {}", path_, what,
                                  bv_index));
    }
    return buf.data.data() + bv.byteOffset + byte_offset;
  }

  void apply_sparse(const tinygltf::Accessor& acc, std::size_t elem_size,
                    std::vector<uint8_t>& data, const std::string& what) const {
    const auto& sp = acc.sparse;
    if (sp.count <= 0) return;
    const std::size_t n = std::size_t(sp.count);
    std::size_t isize = 0;
    switch (sp.indices.componentType) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: isize = 1; break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: isize = 2; break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: isize = 4; break;
      default:
        throw UserError(fmt::format("{}: {}: sparse indices of component type {} (need u8/u16/u32)",
                                    path_, what, sp.indices.componentType));
    }
    const uint8_t* idx = view_bytes(sp.indices.bufferView, std::size_t(sp.indices.byteOffset),
                                    n * isize, what);
    const uint8_t* val =
        view_bytes(sp.values.bufferView, std::size_t(sp.values.byteOffset), n * elem_size, what);
    for (std::size_t i = 0; i < n; ++i) {
      uint32_t k = 0;
      if (isize == 1) {
        k = idx[i];
      } else if (isize == 2) {
        uint16_t v;
        std::memcpy(&v, idx + 2 * i, 2);
        k = v;
      } else {
        std::memcpy(&k, idx + 4 * i, 4);
      }
      if (k >= acc.count) {
        throw UserError(fmt::format("{}: {}: sparse index {} out of range ({} elements)", path_,
                                    what, k, acc.count));
      }
      std::memcpy(&data[std::size_t(k) * elem_size], val + i * elem_size, elem_size);
    }
  }

  void read_positions(int acc_index, const std::string& what, std::vector<Vec3>& out) const {
    if (acc_index < 0 || acc_index >= int(model_.accessors.size())) {
      throw UserError(fmt::format("{}: {}: POSITION accessor {} does not exist", path_, what,
                                  acc_index));
    }
    const tinygltf::Accessor& acc = model_.accessors[acc_index];
    if (acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || acc.type != TINYGLTF_TYPE_VEC3) {
      throw UserError(fmt::format(
          "{}: {}: POSITION must be float VEC3 (accessor {} has component type {}, type {})",
          path_, what, acc_index, acc.componentType, acc.type));
    }
    std::size_t stride = 0;
    std::vector<uint8_t> scratch;
    const uint8_t* p = accessor_data(acc_index, sizeof(Vec3), stride, scratch, what);
    out.resize(acc.count);
    if (acc.count == 0) return;
    if (stride == sizeof(Vec3)) {
      std::memcpy(out.data(), p, acc.count * sizeof(Vec3));
    } else {
      for (std::size_t i = 0; i < acc.count; ++i) std::memcpy(&out[i], p + i * stride, sizeof(Vec3));
    }
  }

  void read_indices(int acc_index, const std::string& what, std::vector<uint32_t>& out) const {
    if (acc_index >= int(model_.accessors.size())) {
      throw UserError(fmt::format("{}: {}: index accessor {} does not exist", path_, what,
                                  acc_index));
    }
    const tinygltf::Accessor& acc = model_.accessors[acc_index];
    std::size_t size = 0;
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: size = 1; break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: size = 2; break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: size = 4; break;
      default:
        throw UserError(fmt::format(
            "{}: {}: indices must be unsigned byte, short or int (accessor {} has component type {})",
            path_, what, acc_index, acc.componentType));
    }
    if (acc.type != TINYGLTF_TYPE_SCALAR) {
      throw UserError(fmt::format("{}: {}: indices must be SCALAR (accessor {} has type {})",
                                  path_, what, acc_index, acc.type));
    }
    std::size_t stride = 0;
    std::vector<uint8_t> scratch;
    const uint8_t* p = accessor_data(acc_index, size, stride, scratch, what);
    const std::size_t n = acc.count;
    out.resize(n);
    if (size == 4) {
      if (stride == 4) {
        std::memcpy(out.data(), p, n * 4);
      } else {
        for (std::size_t i = 0; i < n; ++i) std::memcpy(&out[i], p + i * stride, 4);
      }
    } else if (size == 2) {
      for (std::size_t i = 0; i < n; ++i) {
        uint16_t v;
        std::memcpy(&v, p + i * stride, 2);
        out[i] = v;
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) out[i] = p[i * stride];
    }
  }

  void add_mesh(int mesh_index, const dmat4& world) {
    if (mesh_index >= int(model_.meshes.size())) {
      throw UserError(fmt::format("{}: mesh {} does not exist ({} meshes)", path_, mesh_index,
                                  model_.meshes.size()));
    }
    const tinygltf::Mesh& mesh = model_.meshes[mesh_index];
    for (int pi = 0; pi < int(mesh.primitives.size()); ++pi) {
      const tinygltf::Primitive& prim = mesh.primitives[pi];
      const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
          mode != TINYGLTF_MODE_TRIANGLE_FAN) {
        ++skipped_primitives_;
        continue;
      }
      const auto pos_it = prim.attributes.find("POSITION");
      if (pos_it == prim.attributes.end()) {
        ++skipped_no_position_;
        continue;
      }
      const std::string what = prim_name(mesh_index, pi);
      read_positions(pos_it->second, what, verts_);
      if (prim.indices >= 0) {
        read_indices(prim.indices, what, idx_);
        const std::size_t nv = verts_.size();
        for (std::size_t i = 0; i < idx_.size(); ++i) {
          if (idx_[i] >= nv) {
            throw UserError(fmt::format("{}: {}: index {} (at position {}) out of range, POSITION "
                                        "has {} vertices",
                                        path_, what, idx_[i], i, nv));
          }
        }
      } else {
        idx_.resize(verts_.size());
        for (std::size_t i = 0; i < idx_.size(); ++i) idx_[i] = uint32_t(i);
      }
      transform(world);
      emit(mode);
    }
  }

  /// Applies WORLD to verts_ in place, in double, once per vertex.
  void transform(const dmat4& m) {
    if (is_identity(m)) return;
    for (Vec3& v : verts_) {
      const double x = v.x, y = v.y, z = v.z;
      v.x = float(m[0][0] * x + m[1][0] * y + m[2][0] * z + m[3][0]);
      v.y = float(m[0][1] * x + m[1][1] * y + m[2][1] * z + m[3][1]);
      v.z = float(m[0][2] * x + m[1][2] * y + m[2][2] * z + m[3][2]);
    }
  }

  /// Appends the triangles of idx_ over verts_ in glTF's vertex order:
  /// strips p_i = (v_i, v_{i+1+i%2}, v_{i+2-i%2}), fans p_i = (v_{i+1}, v_{i+2}, v_0),
  /// so that every triangle of a strip or fan has the winding of the first.
  void emit(int mode) {
    std::vector<Vec3>& out = scene_.positions;
    const std::size_t n = idx_.size();
    const uint32_t* ix = idx_.data();
    const Vec3* v = verts_.data();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      const std::size_t tris = n / 3;
      leftover_indices_ += n % 3;
      const std::size_t start = out.size();
      out.resize(start + 3 * tris);
      Vec3* o = out.data() + start;
      for (std::size_t i = 0; i < 3 * tris; ++i) o[i] = v[ix[i]];
    } else if (n >= 3) {
      const std::size_t tris = n - 2;
      const std::size_t start = out.size();
      out.resize(start + 3 * tris);
      Vec3* o = out.data() + start;
      for (std::size_t i = 0; i < tris; ++i, o += 3) {
        if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
          o[0] = v[ix[i]];
          o[1] = v[ix[i + 1 + (i & 1)]];
          o[2] = v[ix[i + 2 - (i & 1)]];
        } else {
          o[0] = v[ix[i + 1]];
          o[1] = v[ix[i + 2]];
          o[2] = v[ix[0]];
        }
      }
    }
  }

  const std::string& path_;
  const tinygltf::Model& model_;
  Scene& scene_;
  std::vector<char> on_path_;
  std::vector<Vec3> verts_;    // reused across primitives
  std::vector<uint32_t> idx_;  // reused across primitives
  std::size_t skipped_primitives_ = 0;
  std::size_t skipped_no_position_ = 0;
  std::size_t leftover_indices_ = 0;
};

}  // namespace

Scene load_gltf(const std::string& path) {
  const bool binary_magic = check_file(path);
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  // .glb is always binary; a .gltf that starts with the binary magic is read
  // as what it is.
  const bool binary = ext == ".glb" || binary_magic;

  precheck_required_extensions(path, binary);
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) {
    if (err.empty()) err = "tinygltf gave no reason";
    throw UserError(fmt::format("{}: not a valid glTF file: {}", path, trim(err)));
  }

  Scene scene;
  scene.name = path;
  scene.source = "gltf";
  GltfReader(path, model, scene).run();
  finalize_scene(scene);
  return scene;
}

}  // namespace ts
