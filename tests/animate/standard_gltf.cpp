// Read with nlohmann::json and the glb's binary chunk directly, not tinygltf: the Debian
// tinygltf is built without an image decoder and refuses a glb with embedded images.
#include "animate/standard_gltf.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "animate/gltf_validator.h"
#include "model/kinematics.h"
#include "model/skeleton.h"

namespace scanrig::testing {
namespace {

using nlohmann::json;

int components_of(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 0;
}

// A buffer view's bytes inside the binary chunk.
StatusOr<std::string> view_bytes(const json& g, const std::string& bin, int view_index) {
  const json& view = g["bufferViews"].at(view_index);
  const size_t offset = view.value("byteOffset", size_t{0}), length = view["byteLength"];
  if (offset + length > bin.size()) return absl::InvalidArgumentError("a view beyond the buffer");
  return bin.substr(offset, length);
}

// The accessor's elements as doubles (FLOAT, or normalised/unnormalised unsigned integers).
StatusOr<std::vector<double>> read_accessor(const json& g, const std::string& bin, int index,
                                            int* components) {
  const json& a = g["accessors"].at(index);
  if (!a.contains("bufferView")) return absl::InvalidArgumentError("an accessor without data");
  const json& view = g["bufferViews"].at(a["bufferView"].get<int>());
  const int n = components_of(a["type"]);
  const int type = a["componentType"];
  const int size = type == 5126 || type == 5125 ? 4 : type == 5123 ? 2 : type == 5121 ? 1 : 0;
  if (n == 0 || size == 0) return absl::InvalidArgumentError("an accessor type this reader lacks");
  const bool normalized = a.value("normalized", false);
  const size_t count = a["count"];
  const size_t stride = view.value("byteStride", size_t(n) * size);
  const size_t base = view.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0});
  std::vector<double> out(count * n);
  for (size_t i = 0; i < count; ++i) {
    for (int c = 0; c < n; ++c) {
      const size_t at = base + i * stride + size_t(c) * size;
      if (at + size > bin.size()) return absl::InvalidArgumentError("accessor beyond its buffer");
      const char* p = bin.data() + at;
      double v = 0;
      if (type == 5126) {
        float f;
        std::memcpy(&f, p, 4);
        v = f;
      } else if (type == 5125) {
        uint32_t u;
        std::memcpy(&u, p, 4);
        v = u;
      } else if (type == 5123) {
        uint16_t u;
        std::memcpy(&u, p, 2);
        v = normalized ? u / 65535.0 : u;
      } else {
        const auto u = static_cast<uint8_t>(*p);
        v = normalized ? u / 255.0 : u;
      }
      out[i * n + c] = v;
    }
  }
  *components = n;
  return out;
}

}  // namespace

StatusOr<StandardPrimitive> read_standard_primitive(const std::filesystem::path& path,
                                                    int mesh_index) {
  const json g = glb_json_chunk(path);
  const std::string bin = glb_binary_chunk(path);
  if (g.is_discarded()) return absl::InvalidArgumentError(path.string() + " is not a glb");
  if (mesh_index < 0 || mesh_index >= static_cast<int>(g["meshes"].size())) {
    return absl::InvalidArgumentError("no such mesh");
  }
  const json& prim = g["meshes"][mesh_index]["primitives"].at(0);
  if (prim.contains("extensions")) {
    return absl::InvalidArgumentError("the primitive needs an extension");
  }
  StandardPrimitive out;
  TriangleMesh& mesh = out.mesh;
  auto attribute = [&](const char* name, int want) -> StatusOr<std::vector<double>> {
    if (!prim["attributes"].contains(name)) return std::vector<double>{};
    int n = 0;
    SCANRIG_ASSIGN_OR_RETURN(std::vector<double> v,
                             read_accessor(g, bin, prim["attributes"][name].get<int>(), &n));
    if (n != want) return absl::InvalidArgumentError(absl::StrCat(name, " has ", n, " components"));
    return v;
  };
  SCANRIG_ASSIGN_OR_RETURN(const auto pos, attribute("POSITION", 3));
  SCANRIG_ASSIGN_OR_RETURN(const auto nor, attribute("NORMAL", 3));
  SCANRIG_ASSIGN_OR_RETURN(const auto uv, attribute("TEXCOORD_0", 2));
  SCANRIG_ASSIGN_OR_RETURN(const auto tan, attribute("TANGENT", 4));
  const size_t n = pos.size() / 3;
  for (size_t i = 0; i < n; ++i)
    mesh.positions.push_back({pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]});
  if (nor.size() == 3 * n)
    for (size_t i = 0; i < n; ++i)
      mesh.normals.push_back({nor[3 * i], nor[3 * i + 1], nor[3 * i + 2]});
  if (uv.size() == 2 * n)
    for (size_t i = 0; i < n; ++i) mesh.uvs.push_back({uv[2 * i], 1.0 - uv[2 * i + 1]});
  if (tan.size() == 4 * n)
    for (size_t i = 0; i < n; ++i)
      out.tangents.push_back({{tan[4 * i], tan[4 * i + 1], tan[4 * i + 2]}, tan[4 * i + 3]});
  SCANRIG_ASSIGN_OR_RETURN(const auto joints, attribute("JOINTS_0", 4));
  SCANRIG_ASSIGN_OR_RETURN(const auto weights, attribute("WEIGHTS_0", 4));
  if (joints.size() == 4 * n && weights.size() == 4 * n && g.contains("skins")) {
    // JOINTS_0 indexes the skin's joint list; its nodes are named after our joints.
    const json& skin_joints = g["skins"][0]["joints"];
    mesh.skin.resize(n);
    for (size_t i = 0; i < 4 * n; ++i) {
      const size_t k = size_t(joints[i]);
      if (k >= skin_joints.size()) return absl::InvalidArgumentError("a joint outside the skin");
      const std::string node = g["nodes"][skin_joints[k].get<int>()].value("name", "");
      const int joint = joint_by_name(node);
      if (weights[i] > 0 && joint < 0) {
        return absl::InvalidArgumentError("a weight on node '" + node + "', not one of our joints");
      }
      mesh.skin[i / 4].bone[i % 4] = std::max(joint, 0);  // a zero weight's joint is moot
      mesh.skin[i / 4].weight[i % 4] = weights[i];
    }
  }
  int one = 0;
  SCANRIG_ASSIGN_OR_RETURN(const auto idx, read_accessor(g, bin, prim["indices"].get<int>(), &one));
  for (size_t f = 0; 3 * f + 2 < idx.size(); ++f) {
    const Face face{int32_t(idx[3 * f]), int32_t(idx[3 * f + 1]), int32_t(idx[3 * f + 2])};
    for (int k = 0; k < 3; ++k) {
      if (face[k] < 0 || size_t(face[k]) >= n) return absl::InvalidArgumentError("bad index");
    }
    mesh.faces.push_back(face);
  }
  if (!mesh.uvs.empty()) mesh.uv_faces = mesh.faces;
  if (prim.contains("material")) {
    const json& material = g["materials"].at(prim["material"].get<int>());
    if (material.contains("normalTexture")) {
      const json& nt = material["normalTexture"];
      out.normal_scale = nt.value("scale", 1.0);
      const json& image =
          g["images"].at(g["textures"].at(nt["index"].get<int>())["source"].get<int>());
      SCANRIG_ASSIGN_OR_RETURN(const std::string png,
                               view_bytes(g, bin, image["bufferView"].get<int>()));
      const std::filesystem::path tmp = path.string() + ".normal_texture.png";
      {
        std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
        file << png;
      }
      StatusOr<Image> decoded = read_png(tmp.string());
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      if (!decoded.ok()) return decoded.status();
      out.normal_map = std::move(*decoded);
    }
  }
  return out;
}

double shading_difference(const Image& a, const Image& b, const Image& c, int* pixels) {
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    if (a.pixels[i].a != 255 || b.pixels[i].a != 255 || c.pixels[i].a != 255) continue;
    sum += std::abs(int(a.pixels[i].g) - int(b.pixels[i].g));
    ++n;
  }
  *pixels = n;
  return n ? sum / n : 0;
}

StandardPrimitive pose_primitive(const StandardPrimitive& rest, const Skeleton& skeleton,
                                 const Pose& pose) {
  StandardPrimitive out = rest;
  const SkeletonState state = forward_kinematics(skeleton, pose);
  for (size_t i = 0; i < rest.mesh.positions.size(); ++i) {
    const SkinInfluences& skin = rest.mesh.skin[i];
    out.mesh.positions[i] = skinned_point(skeleton, state, skin, rest.mesh.positions[i]);
    Mat3 blend = Mat3::zero();
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const Mat3& r = state.joint_world[skin.bone[k]].linear;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) blend(a, b) += skin.weight[k] * r(a, b);
    }
    if (i < rest.mesh.normals.size())
      out.mesh.normals[i] = normalized(blend * rest.mesh.normals[i]);
    if (i < rest.tangents.size()) {
      out.tangents[i].direction = normalized(blend * rest.tangents[i].direction);
    }
  }
  return out;
}

}  // namespace scanrig::testing
