#include "model/template_io.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"
#include "model/landmarks.h"
#include "model/makehuman_import.h"
#include "model/mannequin.h"
#include "model/template.h"
#include "model/template_cache.h"

namespace scanrig {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr int kMeshNode = kJointCount;  // nodes 0..16 are the joints, 17 the mesh

// ---- glTF writing -------------------------------------------------------------------------

struct BufferWriter {
  tinygltf::Model* model;
  std::vector<unsigned char>& bytes() { return model->buffers[0].data; }

  // Appends raw data as a new buffer view (4-byte aligned) and returns its index.
  int view(const void* data, size_t size, int target) {
    auto& b = bytes();
    while (b.size() % 4) b.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = b.size();
    v.byteLength = size;
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    b.insert(b.end(), p, p + size);
    model->bufferViews.push_back(v);
    return static_cast<int>(model->bufferViews.size()) - 1;
  }

  int accessor(int view_index, int component_type, int type, size_t count,
               std::vector<double> min = {}, std::vector<double> max = {}) {
    tinygltf::Accessor a;
    a.bufferView = view_index;
    a.componentType = component_type;
    a.type = type;
    a.count = count;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    model->accessors.push_back(a);
    return static_cast<int>(model->accessors.size()) - 1;
  }
};

std::vector<double> quaternion_xyzw(const Mat3& r) {
  // Shepperd's method: pick the largest diagonal term for stability.
  const double tr = r(0, 0) + r(1, 1) + r(2, 2);
  double x, y, z, w;
  if (tr > 0) {
    const double s = 2 * std::sqrt(tr + 1);
    w = 0.25 * s, x = (r(2, 1) - r(1, 2)) / s, y = (r(0, 2) - r(2, 0)) / s,
    z = (r(1, 0) - r(0, 1)) / s;
  } else if (r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(0, 0) - r(1, 1) - r(2, 2));
    w = (r(2, 1) - r(1, 2)) / s, x = 0.25 * s, y = (r(0, 1) + r(1, 0)) / s,
    z = (r(0, 2) + r(2, 0)) / s;
  } else if (r(1, 1) > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(1, 1) - r(0, 0) - r(2, 2));
    w = (r(0, 2) - r(2, 0)) / s, x = (r(0, 1) + r(1, 0)) / s, y = 0.25 * s,
    z = (r(1, 2) + r(2, 1)) / s;
  } else {
    const double s = 2 * std::sqrt(1 + r(2, 2) - r(0, 0) - r(1, 1));
    w = (r(1, 0) - r(0, 1)) / s, x = (r(0, 2) + r(2, 0)) / s, y = (r(1, 2) + r(2, 1)) / s,
    z = 0.25 * s;
  }
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  return {x / n, y / n, z / n, w / n};
}

// ---- glTF reading -------------------------------------------------------------------------

// Reads accessor `index` as `count` x `components` doubles (normalised integers scaled to
// [0, 1]), checking every offset against the buffer.
StatusOr<std::vector<double>> read_accessor(const tinygltf::Model& m, int index, int type,
                                            const std::string& what, int64_t max_count) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    return absl::InvalidArgumentError(absl::StrCat(what, ": accessor ", index, " does not exist"));
  const tinygltf::Accessor& a = m.accessors[index];
  if (a.type != type)
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": accessor has type ", a.type, ", expected ", type));
  if (a.sparse.isSparse)
    return absl::InvalidArgumentError(what + ": sparse accessors are not supported");
  if (static_cast<int64_t>(a.count) > max_count)
    return absl::ResourceExhaustedError(
        absl::StrCat(what, ": ", a.count, " elements exceed the cap of ", max_count));
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size()))
    return absl::InvalidArgumentError(what + ": accessor has no valid buffer view");
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size()))
    return absl::InvalidArgumentError(what + ": buffer view has no valid buffer");
  const auto& data = m.buffers[v.buffer].data;
  const int comps = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  const int stride = a.ByteStride(v);
  if (comps <= 0 || size <= 0 || stride <= 0)
    return absl::InvalidArgumentError(what + ": invalid component type or stride");
  const uint64_t begin = static_cast<uint64_t>(v.byteOffset) + a.byteOffset;
  const uint64_t view_end = static_cast<uint64_t>(v.byteOffset) + v.byteLength;
  if (view_end > data.size())
    return absl::InvalidArgumentError(what + ": buffer view runs past the end of the buffer");
  if (a.count > 0 &&
      begin + static_cast<uint64_t>(stride) * (a.count - 1) + comps * size > view_end)
    return absl::InvalidArgumentError(what + ": accessor runs past the end of its buffer view");
  std::vector<double> out(a.count * comps);
  for (size_t i = 0; i < a.count; ++i) {
    const unsigned char* p = data.data() + begin + stride * i;
    for (int c = 0; c < comps; ++c) {
      const unsigned char* q = p + c * size;
      double value = 0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, q, 4);
          value = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          value = *q;
          if (a.normalized) value /= 255.0;
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t s;
          std::memcpy(&s, q, 2);
          value = a.normalized ? s / 65535.0 : s;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, q, 4);
          value = u;
          break;
        }
        default:
          return absl::InvalidArgumentError(
              absl::StrCat(what, ": unsupported component type ", a.componentType));
      }
      if (!std::isfinite(value))
        return absl::InvalidArgumentError(absl::StrCat(what, ": element ", i, " is not finite"));
      out[i * comps + c] = value;
    }
  }
  return out;
}

// ---- sidecar JSON --------------------------------------------------------------------------

json vec_json(Vec3 v) { return json::array({v.x, v.y, v.z}); }

const char* kind_name(LandmarkDefinition::Kind kind) {
  switch (kind) {
    case LandmarkDefinition::Kind::kJoint:
      return "joint";
    case LandmarkDefinition::Kind::kSite:
      return "site";
    case LandmarkDefinition::Kind::kSurface:
      return "surface";
  }
  return "?";
}

// Pulls typed fields out of the sidecar, remembering the first problem with its JSON path.
class Fields {
 public:
  const std::string& error() const { return error_; }
  bool ok() const { return error_.empty(); }

  const json* get(const json& o, const std::string& key, const std::string& path) {
    if (!ok()) return nullptr;
    if (!o.is_object()) return fail(path + " must be an object");
    auto it = o.find(key);
    if (it == o.end()) return fail(path + "." + key + " is missing");
    return &*it;
  }
  double number(const json& o, const std::string& key, const std::string& path) {
    const json* v = get(o, key, path);
    if (!v) return 0;
    if (!v->is_number() || !std::isfinite(v->get<double>()))
      return fail(path + "." + key + " must be a finite number"), 0;
    return v->get<double>();
  }
  int integer(const json& o, const std::string& key, const std::string& path) {
    const json* v = get(o, key, path);
    if (!v) return 0;
    if (!v->is_number_integer() || v->get<int64_t>() < -1 || v->get<int64_t>() > (1 << 30))
      return fail(path + "." + key + " must be an integer"), 0;
    return v->get<int>();
  }
  std::string string(const json& o, const std::string& key, const std::string& path) {
    const json* v = get(o, key, path);
    if (!v) return {};
    if (!v->is_string()) return fail(path + "." + key + " must be a string"), std::string();
    return v->get<std::string>();
  }
  Vec3 vec3(const json& o, const std::string& key, const std::string& path) {
    const json* v = get(o, key, path);
    if (!v) return {};
    if (!v->is_array() || v->size() != 3)
      return fail(path + "." + key + " must be an array of 3 numbers"), Vec3{};
    Vec3 r;
    for (int k = 0; k < 3; ++k) {
      if (!(*v)[k].is_number() || !std::isfinite((*v)[k].get<double>()))
        return fail(path + "." + key + " must be an array of 3 finite numbers"), Vec3{};
      r[k] = (*v)[k].get<double>();
    }
    return r;
  }
  const json* array(const json& o, const std::string& key, const std::string& path) {
    const json* v = get(o, key, path);
    if (v && !v->is_array()) return fail(path + "." + key + " must be an array");
    return v;
  }
  std::vector<int32_t> int_array(const json& o, const std::string& key, const std::string& path) {
    const json* v = array(o, key, path);
    std::vector<int32_t> out;
    if (!v) return out;
    out.reserve(v->size());
    for (const json& e : *v) {
      if (!e.is_number_integer() || e.get<int64_t>() < -1 || e.get<int64_t>() > (1 << 30)) {
        fail(path + "." + key + " must hold integers");
        return {};
      }
      out.push_back(e.get<int32_t>());
    }
    return out;
  }
  std::nullptr_t fail(const std::string& message) {
    if (error_.empty()) error_ = message;
    return nullptr;
  }

 private:
  std::string error_;
};

int length_group_by_name(const std::string& name) {
  for (int g = 0; g < kLengthGroupCount; ++g)
    if (length_group_name(g) == name) return g;
  return -1;
}

Status check_name(const std::string& name) {
  if (name.empty() || name.size() > 100 ||
      !std::all_of(name.begin(), name.end(),
                   [](char c) {
                     return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
                            c == '.';
                   }) ||
      name[0] == '.')
    return absl::InvalidArgumentError(absl::StrCat(
        "template name '", name, "' must be 1-100 characters of letters, digits, _ - ."));
  return absl::OkStatus();
}

}  // namespace

StatusOr<GlbVertexMap> write_rigged_glb(const TriangleMesh& mesh, const Skeleton& skeleton,
                                        const std::string& path, const RiggedGlbOptions& options) {
  const size_t nv = mesh.positions.size();
  if (nv == 0 || mesh.faces.empty())
    return absl::InvalidArgumentError("write_rigged_glb: the mesh is empty");
  if (mesh.skin.size() != nv)
    return absl::InvalidArgumentError("write_rigged_glb: the mesh needs one skin entry a vertex");
  if (!mesh.normals.empty() && mesh.normals.size() != nv)
    return absl::InvalidArgumentError("write_rigged_glb: normals do not match the vertices");
  const bool has_uv = mesh.has_uvs();
  if (has_uv && mesh.uv_faces.size() != mesh.faces.size())
    return absl::InvalidArgumentError("write_rigged_glb: uv_faces do not match the faces");
  if (!options.joint_rotations.empty() &&
      options.joint_rotations.size() != static_cast<size_t>(kJointCount))
    return absl::InvalidArgumentError("write_rigged_glb: need one joint rotation per joint");

  // One glTF vertex per distinct (position, uv) corner.
  GlbVertexMap map;
  std::map<std::pair<int32_t, int32_t>, uint32_t> corner_vertex;
  std::vector<uint32_t> indices;
  indices.reserve(3 * mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t p = mesh.faces[f][k];
      const int32_t u = has_uv ? mesh.uv_faces[f][k] : -1;
      if (p < 0 || p >= static_cast<int32_t>(nv) ||
          (has_uv && (u < 0 || u >= static_cast<int32_t>(mesh.uvs.size()))))
        return absl::InvalidArgumentError(
            absl::StrCat("write_rigged_glb: face ", f, " has an index out of range"));
      auto [it, inserted] =
          corner_vertex.try_emplace({p, u}, static_cast<uint32_t>(map.position.size()));
      if (inserted) {
        map.position.push_back(p);
        map.uv.push_back(u);
      }
      indices.push_back(it->second);
    }
  }
  const size_t n = map.position.size();
  std::vector<float> pos(3 * n), nor(3 * n), uv(2 * n), weights(4 * n);
  std::vector<uint16_t> joints(4 * n);
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  for (size_t i = 0; i < n; ++i) {
    const int32_t p = map.position[i];
    for (int c = 0; c < 3; ++c) {
      pos[3 * i + c] = static_cast<float>(mesh.positions[p][c]);
      lo[c] = std::min(lo[c], static_cast<double>(pos[3 * i + c]));
      hi[c] = std::max(hi[c], static_cast<double>(pos[3 * i + c]));
      if (!mesh.normals.empty()) nor[3 * i + c] = static_cast<float>(mesh.normals[p][c]);
    }
    if (has_uv) {
      uv[2 * i] = static_cast<float>(mesh.uvs[map.uv[i]].x);
      uv[2 * i + 1] = static_cast<float>(1.0 - mesh.uvs[map.uv[i]].y);
    }
    for (int k = 0; k < 4; ++k) {
      const int32_t bone = mesh.skin[p].bone[k];
      if (bone < 0 || bone >= kJointCount)
        return absl::InvalidArgumentError(
            absl::StrCat("write_rigged_glb: vertex ", p, " is weighted to bone ", bone));
      joints[4 * i + k] = static_cast<uint16_t>(bone);
      weights[4 * i + k] = static_cast<float>(mesh.skin[p].weight[k]);
    }
  }

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = options.generator;
  model.buffers.resize(1);
  BufferWriter w{&model};
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      w.accessor(w.view(pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, lo, hi);
  if (!mesh.normals.empty())
    prim.attributes["NORMAL"] =
        w.accessor(w.view(nor.data(), nor.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  if (has_uv)
    prim.attributes["TEXCOORD_0"] =
        w.accessor(w.view(uv.data(), uv.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, n);
  prim.attributes["JOINTS_0"] =
      w.accessor(w.view(joints.data(), joints.size() * 2, TINYGLTF_TARGET_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, n);
  prim.attributes["WEIGHTS_0"] =
      w.accessor(w.view(weights.data(), weights.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, n);
  prim.indices =
      w.accessor(w.view(indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  tinygltf::Mesh gmesh;
  gmesh.name = options.mesh_name;
  gmesh.primitives.push_back(prim);
  model.meshes.push_back(gmesh);

  // Joints: node j is joint j; rest local frames coincide with the world frame (skeleton.h),
  // so local translation = offset from the parent and the inverse bind matrix is a translation.
  std::vector<float> ibm(16 * kJointCount, 0.0f);
  model.nodes.resize(kJointCount + 1);
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& spec = skeleton.joints[j];
    if (spec.parent >= j || spec.parent < -1)
      return absl::InvalidArgumentError(
          absl::StrCat("write_rigged_glb: joint ", j, " has parent ", spec.parent));
    tinygltf::Node& node = model.nodes[j];
    node.name = std::string(joint_name(j));
    const Vec3 parent = spec.parent >= 0 ? skeleton.joints[spec.parent].rest_position : Vec3{};
    const Vec3 t = spec.rest_position - parent;
    node.translation = {t.x, t.y, t.z};
    if (!options.joint_rotations.empty())
      node.rotation = quaternion_xyzw(options.joint_rotations[j]);
    if (spec.parent >= 0) model.nodes[spec.parent].children.push_back(j);
    float* m = &ibm[16 * j];
    m[0] = m[5] = m[10] = m[15] = 1.0f;
    m[12] = static_cast<float>(-spec.rest_position.x);
    m[13] = static_cast<float>(-spec.rest_position.y);
    m[14] = static_cast<float>(-spec.rest_position.z);
  }
  model.nodes[kMeshNode].name = options.mesh_name;
  model.nodes[kMeshNode].mesh = 0;
  model.nodes[kMeshNode].skin = 0;
  tinygltf::Skin skin;
  skin.name = "skeleton";
  skin.skeleton = kRoot;
  for (int j = 0; j < kJointCount; ++j) skin.joints.push_back(j);
  skin.inverseBindMatrices =
      w.accessor(w.view(ibm.data(), ibm.size() * 4, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                 TINYGLTF_TYPE_MAT4, kJointCount);
  model.skins.push_back(skin);
  tinygltf::Scene scene;
  scene.nodes = {kRoot, kMeshNode};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  std::error_code ec;
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  tinygltf::TinyGLTF gltf;
  bool ok = false;
  try {
    ok = gltf.WriteGltfSceneToFile(&model, path, false, true, false, true);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("writing '", path, "': ", e.what()));
  }
  if (!ok) return absl::NotFoundError(absl::StrCat("cannot write '", path, "'"));
  return map;
}

StatusOr<RiggedGlb> read_rigged_glb(const std::string& path, const GlbLimits& limits) {
  const std::string where = absl::StrCat("'", path, "': ");
  auto bad = [&](const std::string& what) { return absl::InvalidArgumentError(where + what); };
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return absl::NotFoundError(absl::StrCat("file '", path, "' does not exist"));
  const auto size = fs::file_size(path, ec);
  if (ec) return absl::NotFoundError(where + ec.message());
  if (static_cast<int64_t>(size) > limits.max_bytes)
    return absl::ResourceExhaustedError(
        absl::StrCat(where, size, " bytes exceed the cap of ", limits.max_bytes));
  tinygltf::Model m;
  tinygltf::TinyGLTF gltf;
  std::string err, warn;
  bool loaded = false;
  // From memory: a process that also links Draco gets Draco's copy of tinygltf, built without
  // file-system callbacks, so LoadBinaryFromFile would fail there.
  SCANRIG_ASSIGN_OR_RETURN(const std::string bytes, read_file(path, limits.max_bytes));
  try {
    loaded = gltf.LoadBinaryFromMemory(&m, &err, &warn,
                                       reinterpret_cast<const unsigned char*>(bytes.data()),
                                       static_cast<unsigned int>(bytes.size()));
  } catch (const std::exception& e) {
    return bad(absl::StrCat("not a valid glTF binary (", e.what(), ")"));
  }
  if (!loaded) return bad("not a valid glTF binary: " + (err.empty() ? warn : err));
  if (m.meshes.size() != 1 || m.meshes[0].primitives.size() != 1)
    return bad("expected one mesh with one primitive");
  const tinygltf::Primitive& prim = m.meshes[0].primitives[0];
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
    return bad("the primitive is not a triangle list");
  auto attr = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  if (attr("JOINTS_1") >= 0 || attr("WEIGHTS_1") >= 0)
    return bad("more than 4 influences per vertex (JOINTS_1/WEIGHTS_1) are not supported");
  if (attr("POSITION") < 0) return bad("the primitive has no POSITION");
  if (attr("JOINTS_0") < 0 || attr("WEIGHTS_0") < 0)
    return bad("the primitive has no JOINTS_0/WEIGHTS_0 skin");
  if (prim.indices < 0) return bad("the primitive has no indices");

  RiggedGlb out;
  TriangleMesh& mesh = out.mesh;
  const int64_t cap = limits.max_vertices;
  auto read = [&](int index, int type, const char* what) {
    auto r = read_accessor(m, index, type, where + what, 4 * cap);
    return r;
  };
  SCANRIG_ASSIGN_OR_RETURN(std::vector<double> pos,
                           read(attr("POSITION"), TINYGLTF_TYPE_VEC3, "POSITION"));
  const size_t n = pos.size() / 3;
  if (static_cast<int64_t>(n) > cap)
    return absl::ResourceExhaustedError(
        absl::StrCat(where, n, " vertices exceed the cap of ", cap));
  mesh.positions.resize(n);
  for (size_t i = 0; i < n; ++i) mesh.positions[i] = {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]};
  if (attr("NORMAL") >= 0) {
    SCANRIG_ASSIGN_OR_RETURN(std::vector<double> nor,
                             read(attr("NORMAL"), TINYGLTF_TYPE_VEC3, "NORMAL"));
    if (nor.size() != 3 * n) return bad("NORMAL count differs from POSITION count");
    mesh.normals.resize(n);
    for (size_t i = 0; i < n; ++i)
      mesh.normals[i] = normalized(Vec3{nor[3 * i], nor[3 * i + 1], nor[3 * i + 2]});
  }
  SCANRIG_ASSIGN_OR_RETURN(std::vector<double> idx,
                           read(prim.indices, TINYGLTF_TYPE_SCALAR, "indices"));
  if (idx.size() % 3 != 0) return bad("the index count is not a multiple of 3");
  mesh.faces.resize(idx.size() / 3);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const double v = idx[3 * f + k];
      if (v >= static_cast<double>(n))
        return bad(absl::StrCat("triangle ", f, " refers to vertex ", v, " of ", n));
      mesh.faces[f][k] = static_cast<int32_t>(v);
    }
  }
  if (attr("TEXCOORD_0") >= 0) {
    SCANRIG_ASSIGN_OR_RETURN(std::vector<double> uv,
                             read(attr("TEXCOORD_0"), TINYGLTF_TYPE_VEC2, "TEXCOORD_0"));
    if (uv.size() != 2 * n) return bad("TEXCOORD_0 count differs from POSITION count");
    mesh.uvs.resize(n);
    for (size_t i = 0; i < n; ++i) mesh.uvs[i] = {uv[2 * i], 1.0 - uv[2 * i + 1]};
    mesh.uv_faces = mesh.faces;
  }

  // Skin: joints by H-Anim name.
  if (m.skins.size() != 1) return bad(absl::StrCat("expected one skin, found ", m.skins.size()));
  const tinygltf::Skin& skin = m.skins[0];
  if (skin.joints.size() != static_cast<size_t>(kJointCount))
    return bad(absl::StrCat("the skin has ", skin.joints.size(), " joints, expected ",
                            static_cast<int>(kJointCount)));
  std::vector<int> skin_to_joint(kJointCount, -1);
  std::map<int, int> node_to_joint;
  for (int s = 0; s < kJointCount; ++s) {
    const int node = skin.joints[s];
    if (node < 0 || node >= static_cast<int>(m.nodes.size()))
      return bad(absl::StrCat("skin joint ", s, " refers to node ", node));
    const int j = joint_by_name(m.nodes[node].name);
    if (j < 0) return bad("skin joint node '" + m.nodes[node].name + "' is not an H-Anim joint");
    if (std::count(skin_to_joint.begin(), skin_to_joint.end(), j))
      return bad("joint '" + m.nodes[node].name + "' appears twice in the skin");
    skin_to_joint[s] = j;
    node_to_joint[node] = j;
  }
  SCANRIG_ASSIGN_OR_RETURN(
      std::vector<double> ibm,
      read(skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4, "inverseBindMatrices"));
  if (ibm.size() != 16 * static_cast<size_t>(kJointCount))
    return bad("inverseBindMatrices must have one matrix per joint");
  for (int s = 0; s < kJointCount; ++s) {
    const double* mm = &ibm[16 * s];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        if (std::abs(mm[4 * c + r] - (r == c ? 1.0 : 0.0)) > 1e-5 && c != 3)
          return bad(absl::StrCat("inverse bind matrix of '",
                                  std::string(joint_name(skin_to_joint[s])),
                                  "' is not a pure translation (rest frames must be the world "
                                  "frame)"));
    out.joint_rest_positions[skin_to_joint[s]] = {-mm[12], -mm[13], -mm[14]};
  }
  out.joint_parents.fill(-1);
  for (size_t node = 0; node < m.nodes.size(); ++node) {
    for (int child : m.nodes[node].children) {
      if (child < 0 || child >= static_cast<int>(m.nodes.size()))
        return bad(absl::StrCat("node ", node, " has a child ", child, " that does not exist"));
      auto c = node_to_joint.find(child);
      auto p = node_to_joint.find(static_cast<int>(node));
      if (c != node_to_joint.end() && p != node_to_joint.end())
        out.joint_parents[c->second] = p->second;
    }
  }

  SCANRIG_ASSIGN_OR_RETURN(std::vector<double> jv,
                           read(attr("JOINTS_0"), TINYGLTF_TYPE_VEC4, "JOINTS_0"));
  SCANRIG_ASSIGN_OR_RETURN(std::vector<double> wv,
                           read(attr("WEIGHTS_0"), TINYGLTF_TYPE_VEC4, "WEIGHTS_0"));
  if (jv.size() != 4 * n || wv.size() != 4 * n)
    return bad("JOINTS_0/WEIGHTS_0 counts differ from POSITION count");
  mesh.skin.resize(n);
  for (size_t i = 0; i < n; ++i) {
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const double w = wv[4 * i + k];
      const double s = jv[4 * i + k];
      if (w < 0) return bad(absl::StrCat("vertex ", i, " has a negative weight"));
      if (s >= static_cast<double>(kJointCount))
        return bad(absl::StrCat("vertex ", i, " refers to skin joint ", s));
      mesh.skin[i].bone[k] = w > 0 ? skin_to_joint[static_cast<int>(s)] : 0;
      mesh.skin[i].weight[k] = w;
      sum += w;
    }
    if (std::abs(sum - 1) > 1e-3)
      return bad(absl::StrCat("skin weights of vertex ", i, " sum to ", sum, ", not 1"));
    for (double& w : mesh.skin[i].weight) w /= sum;  // float storage: renormalise in double
  }
  return out;
}

StatusOr<TriangleMesh> weld_glb_vertices(const TriangleMesh& split, const GlbVertexMap& map) {
  const size_t n = split.positions.size();
  if (map.position.size() != n || map.uv.size() != n)
    return absl::InvalidArgumentError(absl::StrCat("the vertex map has ", map.position.size(),
                                                   " entries for ", n, " glTF vertices"));
  int32_t np = 0, nu = 0;
  for (size_t i = 0; i < n; ++i) {
    if (map.position[i] < 0 || map.position[i] >= static_cast<int32_t>(n))
      return absl::InvalidArgumentError(
          absl::StrCat("vertex map entry ", i, " names position ", map.position[i]));
    if (map.uv[i] < -1 || map.uv[i] >= static_cast<int32_t>(n))
      return absl::InvalidArgumentError(
          absl::StrCat("vertex map entry ", i, " names UV ", map.uv[i]));
    np = std::max(np, map.position[i] + 1);
    nu = std::max(nu, map.uv[i] + 1);
  }
  const bool uv = split.has_uvs();
  if (uv != (nu > 0))
    return absl::InvalidArgumentError(
        "the vertex map and the glb disagree on whether there are UVs");
  TriangleMesh out;
  out.positions.resize(np);
  out.skin.resize(np);
  if (split.has_normals()) out.normals.resize(np);
  if (uv) out.uvs.resize(nu);
  std::vector<char> seen_p(np, 0), seen_u(nu, 0);
  for (size_t i = 0; i < n; ++i) {
    const int32_t p = map.position[i];
    if (!seen_p[p]) {
      seen_p[p] = 1;
      out.positions[p] = split.positions[i];
      out.skin[p] = split.skin[i];
      if (split.has_normals()) out.normals[p] = split.normals[i];
    } else if (distance(out.positions[p], split.positions[i]) > 1e-6) {
      return absl::InvalidArgumentError(
          absl::StrCat("glTF vertices mapped to vertex ", p, " are at different positions"));
    }
    if (uv) {
      if (map.uv[i] < 0) return absl::InvalidArgumentError("the vertex map lacks a UV index");
      seen_u[map.uv[i]] = 1;
      out.uvs[map.uv[i]] = split.uvs[i];
    }
  }
  for (int32_t p = 0; p < np; ++p)
    if (!seen_p[p])
      return absl::InvalidArgumentError(absl::StrCat("no glTF vertex maps to vertex ", p));
  for (int32_t u = 0; u < nu; ++u)
    if (!seen_u[u])
      return absl::InvalidArgumentError(absl::StrCat("no glTF vertex maps to UV ", u));
  out.faces.resize(split.faces.size());
  if (uv) out.uv_faces.resize(split.faces.size());
  for (size_t f = 0; f < split.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      out.faces[f][k] = map.position[split.faces[f][k]];
      if (uv) out.uv_faces[f][k] = map.uv[split.faces[f][k]];
    }
  }
  return out;
}

// ---- templates -------------------------------------------------------------------------------

Status write_template(const Template& tmpl, const std::string& directory) {
  SCANRIG_RETURN_IF_ERROR(check_name(tmpl.name));
  if (const Status s = validate_template(tmpl); !s.ok())
    return annotate(s, "refusing to write an invalid template");
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec)
    return absl::NotFoundError(
        absl::StrCat("cannot create directory '", directory, "': ", ec.message()));
  const std::string glb_name = tmpl.name + ".glb";
  SCANRIG_ASSIGN_OR_RETURN(
      GlbVertexMap map,
      write_rigged_glb(
          tmpl.mesh, tmpl.skeleton, (fs::path(directory) / glb_name).string(),
          RiggedGlbOptions{.joint_rotations = {}, .mesh_name = tmpl.name, .generator = "scanrig"}));

  json j;
  j["format"] = "scanrig-template";
  j["version"] = 1;
  j["name"] = tmpl.name;
  j["glb"] = glb_name;
  j["units"] = "m";
  j["provenance"] = tmpl.provenance;
  const Skeleton& sk = tmpl.skeleton;
  json joints = json::array();
  for (int i = 0; i < kJointCount; ++i) {
    const JointSpec& spec = sk.joints[i];
    json dofs = json::array();
    for (const DofSpec& d : spec.dofs)
      dofs.push_back({{"name", d.name},
                      {"axis", vec_json(d.axis)},
                      {"lower_rad", d.lower_rad},
                      {"upper_rad", d.upper_rad}});
    joints.push_back({{"name", std::string(joint_name(i))},
                      {"length_group", std::string(length_group_name(spec.length_group))},
                      {"segment_axis", vec_json(spec.segment_axis)},
                      {"dofs", dofs}});
  }
  j["joints"] = joints;
  json groups = json::object();
  for (int g = 0; g < kLengthGroupCount; ++g)
    groups[std::string(length_group_name(g))] = {
        {"rest_length_m", sk.length_groups[g].rest_length_m},
        {"lower_m", sk.length_groups[g].lower_m},
        {"upper_m", sk.length_groups[g].upper_m}};
  j["length_groups"] = groups;
  j["max_root_translation_m"] = sk.max_root_translation_m;
  json sites = json::array();
  for (const SiteSpec& s : sk.sites)
    sites.push_back({{"name", s.name},
                     {"joint", std::string(joint_name(s.joint))},
                     {"position", vec_json(s.rest_position)}});
  j["sites"] = sites;
  json landmarks = json::array();
  for (const LandmarkDefinition& d : tmpl.landmarks) {
    json l = {{"name", d.name}, {"kind", kind_name(d.kind)}};
    if (d.kind == LandmarkDefinition::Kind::kJoint) l["joint"] = std::string(joint_name(d.index));
    if (d.kind == LandmarkDefinition::Kind::kSite) l["site"] = sk.sites[d.index].name;
    if (d.kind == LandmarkDefinition::Kind::kSurface) {
      l["face"] = d.face;
      l["barycentric"] = vec_json(d.barycentric);
    }
    landmarks.push_back(l);
  }
  j["landmarks"] = landmarks;
  j["gltf_vertex_map"] = {{"position", map.position}, {"uv", map.uv}};
  const UvChartStats st = uv_chart_stats(tmpl.mesh);
  j["uv_chart"] = {{"charts", st.chart_count},
                   {"flipped_triangles", st.flipped_triangles},
                   {"mean_stretch", st.mean_stretch},
                   {"max_stretch", st.max_stretch}};
  const std::string json_path = (fs::path(directory) / (tmpl.name + ".template.json")).string();
  return write_file(json_path, j.dump(1) + "\n");
}

StatusOr<Template> read_template(const std::string& directory, const std::string& name) {
  SCANRIG_RETURN_IF_ERROR(check_name(name));
  const std::string json_path = (fs::path(directory) / (name + ".template.json")).string();
  const std::string glb_path = (fs::path(directory) / (name + ".glb")).string();
  std::error_code ec;
  if (!fs::is_regular_file(glb_path, ec))
    return absl::NotFoundError(
        absl::StrCat("template '", name, "': '", glb_path, "' does not exist"));
  if (!fs::is_regular_file(json_path, ec))
    return absl::NotFoundError(
        absl::StrCat("template '", name, "': the sidecar '", json_path, "' does not exist"));
  SCANRIG_ASSIGN_OR_RETURN(std::string text, read_file(json_path, 64 << 20));
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return absl::InvalidArgumentError(
        absl::StrCat("'", json_path, "' is not a JSON object (parse error)"));
  Fields f;
  const std::string root = "$";
  if (f.string(j, "format", root) != "scanrig-template" && f.ok())
    f.fail("$.format must be \"scanrig-template\"");
  if (f.integer(j, "version", root) != 1 && f.ok()) f.fail("$.version must be 1");
  if (f.string(j, "units", root) != "m" && f.ok()) f.fail("$.units must be \"m\"");
  if (f.string(j, "name", root) != name && f.ok())
    f.fail(absl::StrCat("$.name is not '", name, "'"));
  Template tmpl;
  tmpl.name = name;
  if (const json* p = f.get(j, "provenance", root); p && p->is_string())
    tmpl.provenance = p->get<std::string>();

  Skeleton& sk = tmpl.skeleton;
  if (const json* joints = f.array(j, "joints", root); joints) {
    if (joints->size() != static_cast<size_t>(kJointCount))
      f.fail(absl::StrCat("$.joints has ", joints->size(), " entries, expected ",
                          static_cast<int>(kJointCount)));
    for (int i = 0; f.ok() && i < kJointCount; ++i) {
      const json& jo = (*joints)[i];
      const std::string path = absl::StrCat("$.joints[", i, "]");
      const std::string jname = f.string(jo, "name", path);
      if (f.ok() && jname != joint_name(i))
        f.fail(absl::StrCat(path, ".name is '", jname, "', expected '", std::string(joint_name(i)),
                            "'"));
      const std::string gname = f.string(jo, "length_group", path);
      const int g = length_group_by_name(gname);
      if (f.ok() && g < 0) f.fail(path + ".length_group '" + gname + "' is unknown");
      sk.joints[i].length_group = g;
      sk.joints[i].segment_axis = f.vec3(jo, "segment_axis", path);
      if (const json* dofs = f.array(jo, "dofs", path); dofs) {
        for (size_t d = 0; f.ok() && d < dofs->size(); ++d) {
          const std::string dp = absl::StrCat(path, ".dofs[", d, "]");
          DofSpec spec;
          spec.name = f.string((*dofs)[d], "name", dp);
          spec.axis = f.vec3((*dofs)[d], "axis", dp);
          spec.lower_rad = f.number((*dofs)[d], "lower_rad", dp);
          spec.upper_rad = f.number((*dofs)[d], "upper_rad", dp);
          sk.joints[i].dofs.push_back(spec);
        }
      }
    }
  }
  if (const json* groups = f.get(j, "length_groups", root); groups) {
    for (int g = 0; f.ok() && g < kLengthGroupCount; ++g) {
      const std::string gname(length_group_name(g));
      const json* gj = f.get(*groups, gname, "$.length_groups");
      if (!gj) break;
      const std::string path = "$.length_groups." + gname;
      sk.length_groups[g] = {f.number(*gj, "rest_length_m", path), f.number(*gj, "lower_m", path),
                             f.number(*gj, "upper_m", path)};
    }
  }
  sk.max_root_translation_m = f.number(j, "max_root_translation_m", root);
  if (const json* sites = f.array(j, "sites", root); sites) {
    for (size_t s = 0; f.ok() && s < sites->size(); ++s) {
      const std::string path = absl::StrCat("$.sites[", s, "]");
      SiteSpec site;
      site.name = f.string((*sites)[s], "name", path);
      const std::string jn = f.string((*sites)[s], "joint", path);
      site.joint = joint_by_name(jn);
      if (f.ok() && site.joint < 0) f.fail(path + ".joint '" + jn + "' is not a joint");
      site.rest_position = f.vec3((*sites)[s], "position", path);
      sk.sites.push_back(site);
    }
  }
  if (const json* lms = f.array(j, "landmarks", root); lms) {
    for (size_t l = 0; f.ok() && l < lms->size(); ++l) {
      const json& lj = (*lms)[l];
      const std::string path = absl::StrCat("$.landmarks[", l, "]");
      LandmarkDefinition d;
      d.name = f.string(lj, "name", path);
      if (f.ok() && !find_landmark(d.name))
        f.fail(path + ".name '" + d.name + "' is not a known landmark");
      const std::string kind = f.string(lj, "kind", path);
      if (!f.ok()) break;
      if (kind == "joint") {
        d.kind = LandmarkDefinition::Kind::kJoint;
        const std::string jn = f.string(lj, "joint", path);
        d.index = joint_by_name(jn);
        if (f.ok() && d.index < 0) f.fail(path + ".joint '" + jn + "' is not a joint");
      } else if (kind == "site") {
        d.kind = LandmarkDefinition::Kind::kSite;
        const std::string sn = f.string(lj, "site", path);
        d.index = -1;
        for (size_t s = 0; s < sk.sites.size(); ++s)
          if (sk.sites[s].name == sn) d.index = static_cast<int>(s);
        if (f.ok() && d.index < 0) f.fail(path + ".site '" + sn + "' is not in $.sites");
      } else if (kind == "surface") {
        d.kind = LandmarkDefinition::Kind::kSurface;
        d.face = f.integer(lj, "face", path);
        d.barycentric = f.vec3(lj, "barycentric", path);
      } else {
        f.fail(path + ".kind '" + kind + "' must be joint, site or surface");
      }
      tmpl.landmarks.push_back(d);
    }
  }
  GlbVertexMap map;
  if (const json* vm = f.get(j, "gltf_vertex_map", root); vm) {
    map.position = f.int_array(*vm, "position", "$.gltf_vertex_map");
    map.uv = f.int_array(*vm, "uv", "$.gltf_vertex_map");
  }
  if (!f.ok()) return absl::InvalidArgumentError(absl::StrCat("'", json_path, "': ", f.error()));

  SCANRIG_ASSIGN_OR_RETURN(RiggedGlb glb, read_rigged_glb(glb_path));
  for (int i = 0; i < kJointCount; ++i) {
    sk.joints[i].parent = glb.joint_parents[i];
    sk.joints[i].rest_position = glb.joint_rest_positions[i];
  }
  StatusOr<TriangleMesh> mesh = weld_glb_vertices(glb.mesh, map);
  if (!mesh.ok())
    return absl::InvalidArgumentError(absl::StrCat("'", json_path, "' and '", glb_path,
                                                   "' do not match: ", mesh.status().message()));
  tmpl.mesh = *std::move(mesh);
  if (const Status s = validate_template(tmpl); !s.ok())
    return annotate(s, absl::StrCat("reading '", glb_path, "'"));
  return tmpl;
}

namespace {

// Bump when the mannequin generator, the humanoid pelt or the makehuman importer would produce
// a different template from the same parameters: the cache keys include it.
constexpr int kGeneratedTemplateVersion = 1;
// The robe variant's own generator version (its tube and skin), part of its cache key.
constexpr int kRobeVariantVersion = 3;
// The arm web's own generator version (its slab and skin), likewise.
constexpr int kArmWebVariantVersion = 1;

std::string pelt_key(const PeltSettings& p) {
  return absl::StrCat("pelt ", p.arap_iterations, " ", p.arap_relative_tolerance, " ", p.min_step,
                      " ", p.refine_iterations, " ", p.refine_relative_tolerance, " ",
                      p.boundary_barrier_fraction, " ", p.margin);
}

StatusOr<Template> validated_variant(const MannequinShape& shape) {
  SCANRIG_ASSIGN_OR_RETURN(Template tmpl, make_mannequin_variant(shape));
  if (const Status s = validate_template(tmpl); !s.ok())
    return annotate(s, absl::StrCat("the generated ", tmpl.name, " is invalid"));
  return tmpl;
}

StatusOr<Template> build_mannequin() {
  Template tmpl = make_mannequin();
  if (!tmpl.mesh.has_uvs()) {
    // The generator makes geometry, skeleton and weights; the pelt UV is cut here.
    SCANRIG_RETURN_IF_ERROR(apply_humanoid_pelt_uv(&tmpl).status());
  }
  if (const Status s = validate_template(tmpl); !s.ok())
    return annotate(s, "the generated mannequin is invalid");
  return tmpl;
}

// The importer's parameters are its settings and its input files' bytes.
StatusOr<std::string> makehuman_key(const std::string& dir, const MakeHumanImportSettings& s) {
  std::string key = absl::StrCat("makehuman v", kGeneratedTemplateVersion, " proxy ", s.proxy,
                                 " vertices ", s.control_vertices, " ", pelt_key(s.pelt));
  for (const std::string& file :
       {std::string("base.obj"), s.proxy + ".obj", s.proxy + ".proxy",
        std::string("default.mhskel"), std::string("default_weights.mhw")}) {
    const fs::path path = fs::path(dir) / file;
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || static_cast<int64_t>(size) > s.max_file_bytes) return std::string();  // no key
    SCANRIG_ASSIGN_OR_RETURN(const std::string bytes, read_file(path.string(), s.max_file_bytes));
    key += absl::StrCat(" ", file, ":", fnv1a64(bytes));
  }
  return key;
}

}  // namespace

StatusOr<Template> load_template(const std::string& name_or_path, const std::string& makehuman_dir,
                                 TemplateCacheReport* cache) {
  if (name_or_path == "mannequin") {
    return cached_template(
        "mannequin",
        absl::StrCat("mannequin v", kGeneratedTemplateVersion, " ", pelt_key(PeltSettings{})),
        build_mannequin, template_cache_dir(), cache);
  }
  if (name_or_path == "makehuman") {
    std::string dir = makehuman_dir;
    if (dir.empty()) {
      const char* env = std::getenv("SCANRIG_MAKEHUMAN_DIR");
      if (env && *env) dir = env;
    }
    if (dir.empty())
      return absl::FailedPreconditionError(
          "template 'makehuman': no MakeHuman folder given; set SCANRIG_MAKEHUMAN_DIR to the "
          "folder with base.obj, proxy741.obj, proxy741.proxy, default.mhskel and "
          "default_weights.mhw (e.g. ../shared/data/base_model)");
    const MakeHumanImportSettings settings;
    const StatusOr<std::string> key = makehuman_key(dir, settings);
    // A missing or unreadable file: the importer's own message says which.
    if (!key.ok() || key->empty()) return import_makehuman(dir, settings);
    return cached_template(
        "makehuman", *key, [&] { return import_makehuman(dir, settings); }, template_cache_dir(),
        cache);
  }
  const fs::path path(name_or_path);
  if (path.extension() != ".glb")
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown template '", name_or_path,
        "': expected 'mannequin', 'makehuman' or a path to a NAME.glb written by write_template"));
  return read_template(path.parent_path().empty() ? "." : path.parent_path().string(),
                       path.stem().string());
}

StatusOr<Template> load_garment_variant(const std::string& name_or_path,
                                        const MannequinShape& shape, TemplateCacheReport* cache) {
  if (name_or_path != "mannequin") {
    return absl::FailedPreconditionError(absl::StrCat(
        "template '", name_or_path, "' has no garment variants (the mannequin has them)"));
  }
  if (!std::isfinite(shape.robe_hem_height_m) || !std::isfinite(shape.arm_web_reach[0]) ||
      !std::isfinite(shape.arm_web_reach[1])) {
    return absl::InvalidArgumentError(
        "garment variant: the hem height or a web's reach is not finite");
  }
  if (shape.plain()) return absl::InvalidArgumentError("garment variant: no garment asked for");
  // Rounded, so that scans of one garment share a cached variant.
  MannequinShape rounded;
  if (shape.robe_hem_height_m > 0) {
    rounded.robe_hem_height_m = std::clamp(std::round(100 * shape.robe_hem_height_m) / 100,
                                           kMinRobeHemHeightM, kMaxRobeHemHeightM);
  }
  for (int side = 0; side < 2; ++side) {
    if (shape.arm_web_reach[side] <= 0) continue;
    rounded.arm_web_reach[side] = std::clamp(std::round(10 * shape.arm_web_reach[side]) / 10,
                                             kMinArmWebReach, kMaxArmWebReach);
  }
  std::string key = absl::StrCat(rounded.name(), " v", kGeneratedTemplateVersion);
  if (rounded.robe_hem_height_m > 0) {
    absl::StrAppend(&key, ".", kRobeVariantVersion, " hem ", rounded.robe_hem_height_m);
  }
  for (int side = 0; side < 2; ++side) {
    if (rounded.arm_web_reach[side] == 0) continue;
    absl::StrAppend(&key, " web", kArmWebVariantVersion, side == 0 ? " l " : " r ",
                    rounded.arm_web_reach[side]);
  }
  absl::StrAppend(&key, " ", pelt_key(PeltSettings{}));
  return cached_template(
      rounded.name(), key, [&] { return validated_variant(rounded); }, template_cache_dir(), cache);
}

}  // namespace scanrig
