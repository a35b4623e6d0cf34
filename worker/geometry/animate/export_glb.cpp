// Extends the template writer's glb (model/template_io.h) with the displacement extension and
// an animation: the file write_rigged_glb produces is read back with tinygltf, amended and
// written again, so there is one rigged-glb writer in the project.
#include "animate/export_glb.h"

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "animate/humanoid_names.h"
#include "core/file_io.h"
#include "imageio/image_file.h"
#include "map/image_io.h"
#include "mesh/measure.h"
#include "model/template_io.h"

namespace scanrig {
namespace {

// Appends bytes as a new 4-byte aligned buffer view of buffer 0.
int append_view(tinygltf::Model& model, const void* data, size_t bytes) {
  auto& buffer = model.buffers[0].data;
  while (buffer.size() % 4) buffer.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

int append_accessor(tinygltf::Model& model, const std::vector<float>& values, int type,
                    int components, bool with_bounds) {
  tinygltf::Accessor a;
  a.bufferView = append_view(model, values.data(), values.size() * sizeof(float));
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = type;
  a.count = values.size() / components;
  if (with_bounds) {
    a.minValues.assign(components, 1e300);
    a.maxValues.assign(components, -1e300);
    for (size_t i = 0; i < values.size(); ++i) {
      const int c = static_cast<int>(i % components);
      a.minValues[c] = std::min<double>(a.minValues[c], values[i]);
      a.maxValues[c] = std::max<double>(a.maxValues[c], values[i]);
    }
  }
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size()) - 1;
}

// The displacement image's PNG: the one given (checked to be a PNG of the image's size), else
// encoded now.
StatusOr<std::vector<unsigned char>> png_bytes(const DisplacementImage& image,
                                               const std::vector<unsigned char>* given) {
  if (!given) return encode_displacement_png(image);
  const std::vector<unsigned char>& bytes = *given;
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 24 || !std::equal(kSignature, kSignature + 8, bytes.begin())) {
    return absl::InvalidArgumentError("the given displacement PNG is not a PNG");
  }
  // The IHDR chunk comes first: big-endian width and height at bytes 16 and 20.
  auto be32 = [&](size_t at) {
    return (uint32_t(bytes[at]) << 24) | (uint32_t(bytes[at + 1]) << 16) |
           (uint32_t(bytes[at + 2]) << 8) | uint32_t(bytes[at + 3]);
  };
  if (be32(16) != uint32_t(image.width) || be32(20) != uint32_t(image.height)) {
    return absl::InvalidArgumentError(absl::StrCat("the given displacement PNG is ", be32(16),
                                                   " x ", be32(20), ", the displacement image ",
                                                   image.width, " x ", image.height));
  }
  return bytes;
}

// Adds `png` as image + texture (linear filtering, mipmaps if asked, clamped) and returns the
// texture's index.
int add_texture(tinygltf::Model& model, const std::string& name,
                const std::vector<unsigned char>& png, bool mipmaps) {
  tinygltf::Image gimage;
  gimage.name = name;
  gimage.mimeType = "image/png";
  gimage.bufferView = append_view(model, png.data(), png.size());
  model.images.push_back(gimage);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter =
      mipmaps ? TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR : TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.name = name;
  texture.source = static_cast<int>(model.images.size()) - 1;
  texture.sampler = static_cast<int>(model.samplers.size()) - 1;
  model.textures.push_back(texture);
  return static_cast<int>(model.textures.size()) - 1;
}

// The one material of an avatar file (matte skin-grey, not the glTF default of a black-looking
// metal), on every primitive; returns its index.
int add_material(tinygltf::Model& model) {
  tinygltf::Material material;
  material.name = "avatar_surface";
  material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.82, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  model.materials.push_back(material);
  const int index = static_cast<int>(model.materials.size()) - 1;
  for (auto& mesh : model.meshes)
    for (auto& prim : mesh.primitives) prim.material = index;
  return index;
}

Status add_displacement(tinygltf::Model& model, const DisplacementImage& image,
                        const std::vector<unsigned char>* given_png) {
  if (image.empty() || image.d_m.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError("the displacement image is empty or its size is wrong");
  }
  DisplacementImage quantised = image;
  quantise(quantised);  // the PNG's offset and scale, which the extension must carry
  SCANRIG_ASSIGN_OR_RETURN(const auto bytes, png_bytes(image, given_png));
  tinygltf::Value::Object tex;
  tex["index"] = tinygltf::Value(add_texture(model, "displacement", bytes, false));
  tex["texCoord"] = tinygltf::Value(0);
  tinygltf::Value::Object ext;
  ext["texture"] = tinygltf::Value(tex);
  // d = offset + scale * s, s the texel's first channel normalised to [0, 1] (q / 65535).
  ext["offset"] = tinygltf::Value(quantised.offset_m);
  ext["scale"] = tinygltf::Value(quantised.scale_m * 65535.0);
  ext["quantisationError"] = tinygltf::Value(quantised.quantisation_error_m);
  model.materials.at(0).extensions[kDisplacementExtension] = tinygltf::Value(ext);
  model.extensionsUsed.push_back(kDisplacementExtension);
  return absl::OkStatus();
}

// GlbExportSettings::floor_y_m, or the control mesh's lowest vertex.
double floor_height(const TriangleMesh& control, const GlbExportSettings& settings) {
  if (!std::isnan(settings.floor_y_m)) return settings.floor_y_m;
  double lowest = std::numeric_limits<double>::infinity();
  for (const Vec3& p : control.positions) lowest = std::min(lowest, p.y);
  return std::isfinite(lowest) ? lowest : 0.0;
}

// The root bone node (see export_glb.h) at (hips x, floor_y, hips z); returns its node index.
// Node 0 (humanoid_root) becomes its child, at its height above the floor.
StatusOr<int> add_root_bone(tinygltf::Model& model, const Skeleton& skeleton, double floor_y) {
  if (model.skins.size() != 1 || model.scenes.size() != 1) {
    return absl::InternalError("the rigged glb has not one skin and one scene");
  }
  if (!std::isfinite(floor_y)) return absl::InvalidArgumentError("the floor height must be finite");
  const Vec3 hips = skeleton.joints[kRoot].rest_position;
  tinygltf::Node root;
  root.name = kRootBoneName;
  root.translation = {hips.x, floor_y, hips.z};
  root.children = {kRoot};
  model.nodes[kRoot].translation = {0, hips.y - floor_y, 0};
  model.nodes.push_back(root);
  const int node = static_cast<int>(model.nodes.size()) - 1;
  for (int& n : model.scenes[0].nodes)
    if (n == kRoot) n = node;
  tinygltf::Skin& skin = model.skins[0];
  // The inverse bind matrices, with the root's (the inverse of its rest translation) appended.
  const tinygltf::Accessor& old = model.accessors.at(skin.inverseBindMatrices);
  const tinygltf::BufferView& view = model.bufferViews.at(old.bufferView);
  std::vector<float> matrices(16 * (old.count + 1));
  std::memcpy(matrices.data(), model.buffers[0].data.data() + view.byteOffset + old.byteOffset,
              16 * sizeof(float) * old.count);
  float* m = &matrices[16 * old.count];
  m[0] = m[5] = m[10] = m[15] = 1;
  m[12] = float(-hips.x), m[13] = float(-floor_y), m[14] = float(-hips.z);
  skin.inverseBindMatrices = append_accessor(model, matrices, TINYGLTF_TYPE_MAT4, 16, false);
  skin.joints.push_back(node);
  skin.skeleton = node;
  return node;
}

// The animation; with a root bone (`root_node` >= 0, on the floor at `floor_y`) the travel goes
// to it and the hips keep their height.
Eigen::Quaterniond to_quaternion(const Mat3& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  return Eigen::Quaterniond(e).normalized();
}

Status add_animation(tinygltf::Model& model, const Skeleton& skeleton,
                     const GlbAnimation& animation, int root_node, double floor_y,
                     const std::array<Mat3, kJointCount>* rest_rotations) {
  // With another rest: r'_j = G_parent r_j G_j^-1 (animate/t_pose.h).
  std::array<Eigen::Quaterniond, kJointCount> rest_q;
  for (int j = 0; j < kJointCount; ++j)
    rest_q[j] =
        rest_rotations ? to_quaternion((*rest_rotations)[j]) : Eigen::Quaterniond::Identity();
  if (animation.poses.empty()) return absl::InvalidArgumentError("the animation has no frames");
  if (!(animation.frame_time_s > 0) || !std::isfinite(animation.frame_time_s)) {
    return absl::InvalidArgumentError("the animation's frame time must be positive");
  }
  const size_t frames = animation.poses.size();
  std::vector<float> times(frames);
  for (size_t f = 0; f < frames; ++f) times[f] = static_cast<float>(f * animation.frame_time_s);
  std::vector<std::vector<float>> rotations(kJointCount, std::vector<float>(4 * frames));
  std::vector<float> root_translation(3 * frames), floor_translation(3 * frames);
  const int dofs = skeleton.dof_count();
  for (size_t f = 0; f < frames; ++f) {
    const Pose& pose = animation.poses[f];
    if (static_cast<int>(pose.dofs.size()) != dofs) {
      return absl::InvalidArgumentError(absl::StrCat(
          "animation frame ", f, " has ", pose.dofs.size(), " DOFs, the skeleton ", dofs));
    }
    int k = 0;
    for (int j = 0; j < kJointCount; ++j) {
      Eigen::Vector3d omega = Eigen::Vector3d::Zero();
      for (const DofSpec& d : skeleton.joints[j].dofs) {
        omega += pose.dofs[k++] * Eigen::Vector3d(d.axis.x, d.axis.y, d.axis.z);
      }
      if (!omega.allFinite()) {
        return absl::InvalidArgumentError(absl::StrCat("animation frame ", f, " is not finite"));
      }
      const double angle = omega.norm();
      Eigen::Quaterniond q = angle < 1e-14
                                 ? Eigen::Quaterniond::Identity()
                                 : Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega / angle));
      if (rest_rotations) {
        const int parent = skeleton.joints[j].parent;
        q = ((parent >= 0 ? rest_q[parent] : Eigen::Quaterniond::Identity()) * q *
             rest_q[j].conjugate())
                .normalized();
      }
      float* out = &rotations[j][4 * f];
      out[0] = float(q.x()), out[1] = float(q.y()), out[2] = float(q.z()), out[3] = float(q.w());
    }
    const Vec3 t = skeleton.joints[kRoot].rest_position + pose.root_translation;
    if (!is_finite(t)) return absl::InvalidArgumentError("a root translation is not finite");
    const Vec3 hips = root_node >= 0 ? Vec3{0, t.y - floor_y, 0} : t;
    root_translation[3 * f] = float(hips.x);
    root_translation[3 * f + 1] = float(hips.y);
    root_translation[3 * f + 2] = float(hips.z);
    floor_translation[3 * f] = float(t.x);
    floor_translation[3 * f + 1] = float(floor_y);
    floor_translation[3 * f + 2] = float(t.z);
  }
  tinygltf::Animation anim;
  anim.name = animation.name;
  const int input = append_accessor(model, times, TINYGLTF_TYPE_SCALAR, 1, true);
  auto add_channel = [&](int node, const char* path_name, int output) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = output;
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(anim.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path_name;
    anim.channels.push_back(channel);
  };
  // Joint nodes are 0..16 in JointId order (model/template_io.cpp); check by name anyway.
  for (int j = 0; j < kJointCount; ++j) {
    if (j >= static_cast<int>(model.nodes.size()) ||
        model.nodes[j].name != std::string(joint_name(j))) {
      return absl::InternalError("the rigged glb's joint nodes are not in JointId order");
    }
    add_channel(j, "rotation", append_accessor(model, rotations[j], TINYGLTF_TYPE_VEC4, 4, false));
  }
  add_channel(kRoot, "translation",
              append_accessor(model, root_translation, TINYGLTF_TYPE_VEC3, 3, false));
  if (root_node >= 0) {
    add_channel(root_node, "translation",
                append_accessor(model, floor_translation, TINYGLTF_TYPE_VEC3, 3, false));
  }
  model.animations.push_back(anim);
  return absl::OkStatus();
}

// The glb just written, read back from memory: the file-system callbacks of tinygltf's header
// are not needed (and are not reliably set when several translation units include it).
StatusOr<tinygltf::Model> read_glb_model(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF gltf;
  std::string err, warn;
  bool ok = false;
  const StatusOr<std::string> read = read_file(path);
  if (!read.ok()) return annotate(read.status(), "re-reading the glb");
  const std::string& bytes = *read;
  if (bytes.empty()) return absl::InternalError(absl::StrCat("re-reading '", path, "' failed"));
  try {
    ok = gltf.LoadBinaryFromMemory(&model, &err, &warn,
                                   reinterpret_cast<const unsigned char*>(bytes.data()),
                                   static_cast<unsigned int>(bytes.size()));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("re-reading '", path, "': ", e.what()));
  }
  if (!ok) return absl::InternalError(absl::StrCat("re-reading '", path, "': ", err));
  if (model.buffers.size() != 1) {
    return absl::InternalError("the rigged glb is expected to have exactly one buffer");
  }
  return model;
}

Status write_glb_model(tinygltf::Model& model, const std::string& path) {
  tinygltf::TinyGLTF gltf;
  std::ostringstream glb;
  bool ok = false;
  try {
    ok = gltf.WriteGltfSceneToStream(&model, glb, false, true);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("writing '", path, "': ", e.what()));
  }
  if (!ok) return absl::InternalError(absl::StrCat("cannot serialise '", path, "'"));
  return write_file(path, glb.str());
}

// A glTF primitive's vertex data, one entry per glTF vertex (a (position, UV) pair of the mesh,
// as write_rigged_glb numbers them), for the Draco encoder.
struct PrimitiveArrays {
  std::vector<float> position, normal, texcoord, tangent;  // 3, 3, 2, 4 per vertex
  std::vector<uint8_t> joints, weights;                    // 4 per vertex; weights sum to 255
  std::vector<uint32_t> indices;
};

// One vertex's skin as glTF bytes: the weights quantised to bytes summing to 255 exactly (the
// rounding onto the largest), and a slot whose weight rounds to 0 names joint 0, so no joint is
// referenced with zero weight.
void append_quantised_skin(const SkinInfluences& sk, PrimitiveArrays* a) {
  uint8_t j[4], w[4];
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += std::max(0.0, sk.weight[k]);
  int total = 0, largest = 0;
  for (int k = 0; k < 4; ++k) {
    const double share = sum > 0 ? std::max(0.0, sk.weight[k]) / sum : (k == 0 ? 1.0 : 0.0);
    w[k] = static_cast<uint8_t>(std::lround(255.0 * share));
    j[k] = static_cast<uint8_t>(w[k] > 0 ? sk.bone[k] : 0);
    total += w[k];
    if (w[k] > w[largest]) largest = k;
  }
  w[largest] = static_cast<uint8_t>(w[largest] + 255 - total);
  a->joints.insert(a->joints.end(), j, j + 4);
  a->weights.insert(a->weights.end(), w, w + 4);
}

// Per-vertex normals, UVs, tangents and skin (append_quantised_skin) of `mesh` at `map`'s glTF
// vertices.
PrimitiveArrays primitive_arrays(const TriangleMesh& mesh, const std::vector<Tangent>& corner,
                                 const GlbVertexMap& map) {
  PrimitiveArrays a;
  const size_t n = map.position.size();
  std::unordered_map<uint64_t, uint32_t> vertex;  // (position << 32 | uv) -> glTF vertex
  auto key = [](int32_t p, int32_t u) { return (uint64_t(uint32_t(p)) << 32) | uint32_t(u); };
  vertex.reserve(n);
  for (size_t i = 0; i < n; ++i) vertex[key(map.position[i], map.uv[i])] = static_cast<uint32_t>(i);
  std::vector<Tangent> tangent(n);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = vertex.at(key(mesh.faces[f][k], mesh.uv_faces[f][k]));
      a.indices.push_back(v);
      tangent[v] = corner[3 * f + k];
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const int32_t p = map.position[i];
    const Vec3 x = mesh.positions[p], nn = mesh.normals[p], t = tangent[i].direction;
    const Vec2 uv = mesh.uvs[map.uv[i]];
    a.position.insert(a.position.end(), {float(x.x), float(x.y), float(x.z)});
    a.normal.insert(a.normal.end(), {float(nn.x), float(nn.y), float(nn.z)});
    a.texcoord.insert(a.texcoord.end(), {float(uv.x), float(1.0 - uv.y)});
    a.tangent.insert(a.tangent.end(),
                     {float(t.x), float(t.y), float(t.z), float(tangent[i].handedness)});
    append_quantised_skin(mesh.skin[p], &a);
  }
  return a;
}

// A byte accessor (JOINTS_0, or WEIGHTS_0 normalised) of 4 components per vertex.
int append_byte_vec4_accessor(tinygltf::Model& model, const std::vector<uint8_t>& values,
                              bool normalized) {
  tinygltf::Accessor a;
  a.bufferView = append_view(model, values.data(), values.size());
  a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
  a.type = TINYGLTF_TYPE_VEC4;
  a.normalized = normalized;
  a.count = values.size() / 4;
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size()) - 1;
}

// The residual layer (map/residual_layer.h: the scan surface no normal volume holds, skinned
// like its nearest control vertex) as one more primitive of the avatar's skinned mesh, so that
// it animates with the rest. It has no chart: its own material, the avatar's colour without
// textures.
Status add_layer_primitive(tinygltf::Model& model, const TriangleMesh& layer) {
  if (layer.faces.empty()) return absl::OkStatus();
  if (!layer.has_skin() || layer.normals.size() != layer.positions.size()) {
    return absl::FailedPreconditionError("the residual layer needs its skin and vertex normals");
  }
  PrimitiveArrays a;
  for (size_t v = 0; v < layer.positions.size(); ++v) {
    const Vec3 x = layer.positions[v];
    // A vertex of degenerate triangles only: any unit normal keeps the file valid.
    const Vec3 n = norm(layer.normals[v]) > 0.5 ? layer.normals[v] : Vec3{0, 1, 0};
    a.position.insert(a.position.end(), {float(x.x), float(x.y), float(x.z)});
    a.normal.insert(a.normal.end(), {float(n.x), float(n.y), float(n.z)});
    for (int k = 0; k < 4; ++k) {
      const int32_t bone = layer.skin[v].bone[k];
      if (layer.skin[v].weight[k] > 0 && (bone < 0 || bone >= kJointCount)) {
        return absl::InvalidArgumentError(
            absl::StrCat("residual layer vertex ", v, " is weighted to bone ", bone));
      }
    }
    append_quantised_skin(layer.skin[v], &a);
  }
  for (const Face& f : layer.faces) {
    for (int k = 0; k < 3; ++k) a.indices.push_back(static_cast<uint32_t>(f[k]));
  }
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      append_accessor(model, a.position, TINYGLTF_TYPE_VEC3, 3, /*with_bounds=*/true);
  prim.attributes["NORMAL"] = append_accessor(model, a.normal, TINYGLTF_TYPE_VEC3, 3, false);
  prim.attributes["JOINTS_0"] = append_byte_vec4_accessor(model, a.joints, false);
  prim.attributes["WEIGHTS_0"] = append_byte_vec4_accessor(model, a.weights, true);
  tinygltf::Accessor indices;
  indices.bufferView = append_view(model, a.indices.data(), a.indices.size() * sizeof(uint32_t));
  indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  indices.type = TINYGLTF_TYPE_SCALAR;
  indices.count = a.indices.size();
  model.accessors.push_back(indices);
  prim.indices = static_cast<int>(model.accessors.size()) - 1;
  tinygltf::Material material;
  material.name = "residual_layer";
  material.pbrMetallicRoughness = model.materials.at(0).pbrMetallicRoughness;
  material.pbrMetallicRoughness.baseColorTexture = tinygltf::TextureInfo();
  material.doubleSided = true;  // an open patch of scan surface: both sides can be seen
  model.materials.push_back(material);
  prim.material = static_cast<int>(model.materials.size()) - 1;
  model.meshes.at(0).primitives.push_back(prim);
  return absl::OkStatus();
}

// One primitive as a Draco buffer plus the glTF attribute names of its Draco attributes.
struct DracoPrimitive {
  std::string bytes;
  int64_t points = 0, faces = 0;
  std::map<std::string, int> unique_ids;  // glTF attribute name -> Draco attribute id
  // Bounds of the decoded (quantised) positions: what POSITION's min and max must state.
  std::vector<double> min{1e300, 1e300, 1e300}, max{-1e300, -1e300, -1e300};
};

StatusOr<DracoPrimitive> encode_draco(const PrimitiveArrays& arrays, const DracoLevelSettings& s) {
  const auto n = static_cast<uint32_t>(arrays.position.size() / 3);
  draco::Mesh dm;
  dm.set_num_points(n);
  DracoPrimitive out;
  auto add = [&](const char* name, draco::GeometryAttribute::Type type, int components,
                 draco::DataType dt, int bytes, bool normalized, const void* values) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, static_cast<uint8_t>(components), dt, normalized, bytes * components, 0);
    draco::PointAttribute* attribute =
        dm.attribute(dm.AddAttribute(ga, /*identity_mapping=*/true, n));
    const auto* p = static_cast<const uint8_t*>(values);
    for (uint32_t i = 0; i < n; ++i) {
      attribute->SetAttributeValue(draco::AttributeValueIndex(i),
                                   p + size_t(i) * bytes * components);
    }
    out.unique_ids[name] = static_cast<int>(attribute->unique_id());
  };
  add("POSITION", draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, 4, false,
      arrays.position.data());
  add("NORMAL", draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32, 4, false,
      arrays.normal.data());
  add("TEXCOORD_0", draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32, 4, false,
      arrays.texcoord.data());
  // Tangents unquantised (generic attributes are stored as given): their handedness must stay
  // exactly +-1 and their length 1.
  add("TANGENT", draco::GeometryAttribute::GENERIC, 4, draco::DT_FLOAT32, 4, false,
      arrays.tangent.data());
  add("JOINTS_0", draco::GeometryAttribute::GENERIC, 4, draco::DT_UINT8, 1, false,
      arrays.joints.data());
  add("WEIGHTS_0", draco::GeometryAttribute::GENERIC, 4, draco::DT_UINT8, 1, true,
      arrays.weights.data());
  dm.SetNumFaces(arrays.indices.size() / 3);
  for (size_t f = 0; f < arrays.indices.size() / 3; ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(arrays.indices[3 * f + k]);
    dm.SetFace(draco::FaceIndex(static_cast<uint32_t>(f)), face);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, s.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, s.normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, s.texcoord_bits);
  enc.SetSpeedOptions(s.speed, s.speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  if (const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer); !st.ok()) {
    return absl::InternalError(absl::StrCat("Draco encoding failed: ", st.error_msg()));
  }
  out.bytes.assign(buffer.data(), buffer.size());
  // The accessors must count the decoder's points, which edgebreaker may renumber (and split at
  // non-manifold vertices): decode once to know them.
  draco::DecoderBuffer in;
  in.Init(out.bytes.data(), out.bytes.size());
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&in);
  if (!decoded.ok()) {
    return absl::InternalError(
        absl::StrCat("a Draco primitive does not decode: ", decoded.status().error_msg()));
  }
  const draco::Mesh& dec_mesh = *decoded.value();
  out.points = dec_mesh.num_points();
  out.faces = dec_mesh.num_faces();
  const draco::PointAttribute* dpos =
      dec_mesh.GetAttributeByUniqueId(static_cast<uint32_t>(out.unique_ids.at("POSITION")));
  if (!dpos) return absl::InternalError("a decoded Draco primitive has no positions");
  for (uint32_t p = 0; p < dec_mesh.num_points(); ++p) {
    float v[3];
    dpos->ConvertValue<float>(dpos->mapped_index(draco::PointIndex(p)), 3, v);
    for (int c = 0; c < 3; ++c) {
      out.min[c] = std::min<double>(out.min[c], v[c]);
      out.max[c] = std::max<double>(out.max[c], v[c]);
    }
  }
  return out;
}

int add_decoded_accessor(tinygltf::Model& model, int component_type, int type, int64_t count) {
  tinygltf::Accessor a;
  a.bufferView = -1;  // the data lives in the Draco buffer
  a.componentType = component_type;
  a.type = type;
  a.count = static_cast<size_t>(count);
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size()) - 1;
}

// Index component type for `vertices` vertices: 16 bits where they fit (65535 is the
// primitive-restart value, which glTF forbids as an index), else 32.
int index_component_type(int64_t vertices) {
  return vertices <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                           : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

// The largest vertex count with 16-bit indices (65535 is the primitive-restart value).
constexpr uint32_t kMaxShortIndexedVertices = 65535;

// `a` cut, by its faces in order, into pieces of at most `max_vertices` vertices each; a vertex
// the faces of two pieces share is in both.
std::vector<PrimitiveArrays> split_by_faces(const PrimitiveArrays& a, uint32_t max_vertices) {
  std::vector<PrimitiveArrays> pieces;
  std::vector<int64_t> local(a.position.size() / 3, -1);  // vertex -> index in the current piece
  std::vector<uint32_t> taken;                            // the current piece's vertices
  auto copy = [](const auto& from, auto& to, uint32_t v, int n) {
    to.insert(to.end(), from.begin() + size_t(v) * n, from.begin() + size_t(v + 1) * n);
  };
  for (size_t f = 0; f < a.indices.size() / 3; ++f) {
    int fresh = 0;
    for (int k = 0; k < 3; ++k) fresh += local[a.indices[3 * f + k]] < 0;
    if (pieces.empty() || taken.size() + fresh > max_vertices) {
      for (const uint32_t v : taken) local[v] = -1;
      taken.clear();
      pieces.emplace_back();
    }
    PrimitiveArrays& piece = pieces.back();
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = a.indices[3 * f + k];
      if (local[v] < 0) {
        local[v] = static_cast<int64_t>(taken.size());
        taken.push_back(v);
        copy(a.position, piece.position, v, 3);
        copy(a.normal, piece.normal, v, 3);
        copy(a.texcoord, piece.texcoord, v, 2);
        copy(a.tangent, piece.tangent, v, 4);
        copy(a.joints, piece.joints, v, 4);
        copy(a.weights, piece.weights, v, 4);
      }
      piece.indices.push_back(static_cast<uint32_t>(local[v]));
    }
  }
  return pieces;
}

// A KHR_draco_mesh_compression primitive of `encoded` with `material`; its buffer is appended.
tinygltf::Primitive draco_primitive(tinygltf::Model& model, const DracoPrimitive& encoded,
                                    int material) {
  tinygltf::Primitive out;
  out.mode = TINYGLTF_MODE_TRIANGLES;
  out.material = material;
  const int pos = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                       encoded.points);
  model.accessors[pos].minValues = encoded.min;
  model.accessors[pos].maxValues = encoded.max;
  out.attributes["POSITION"] = pos;
  out.attributes["NORMAL"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                  TINYGLTF_TYPE_VEC3, encoded.points);
  out.attributes["TEXCOORD_0"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                      TINYGLTF_TYPE_VEC2, encoded.points);
  out.attributes["TANGENT"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                   TINYGLTF_TYPE_VEC4, encoded.points);
  out.attributes["JOINTS_0"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                                    TINYGLTF_TYPE_VEC4, encoded.points);
  const int weights = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                           TINYGLTF_TYPE_VEC4, encoded.points);
  model.accessors[weights].normalized = true;
  out.attributes["WEIGHTS_0"] = weights;
  out.indices = add_decoded_accessor(model, index_component_type(encoded.points),
                                     TINYGLTF_TYPE_SCALAR, 3 * encoded.faces);
  tinygltf::Value::Object attributes;
  for (const auto& [name, id] : encoded.unique_ids) attributes[name] = tinygltf::Value(id);
  tinygltf::Value::Object ext;
  ext["bufferView"] =
      tinygltf::Value(append_view(model, encoded.bytes.data(), encoded.bytes.size()));
  ext["attributes"] = tinygltf::Value(attributes);
  out.extensions[kDracoExtension] = tinygltf::Value(ext);
  return out;
}

// Replaces primitive 0 of mesh 0 by its Draco-compressed form (KHR_draco_mesh_compression,
// listed as required: the primitive keeps no uncompressed data), cut into primitives of at most
// 65535 decoded vertices, with the same material, so that every index buffer is 16-bit: some
// decoders (assimp 5.2) drop 32-bit Draco indices.
Status compress_primitive(tinygltf::Model& model, const PrimitiveArrays& arrays,
                          const DracoLevelSettings& settings) {
  const int material = model.meshes.at(0).primitives.at(0).material;
  // Edgebreaker may split non-manifold vertices, so a piece can decode to more points than it
  // has: cut finer until every piece fits.
  std::vector<DracoPrimitive> encoded;
  for (uint32_t limit = kMaxShortIndexedVertices; encoded.empty(); limit -= limit / 16) {
    if (limit < 3) return absl::InternalError("a Draco primitive does not fit 16-bit indices");
    for (const PrimitiveArrays& piece : split_by_faces(arrays, limit)) {
      SCANRIG_ASSIGN_OR_RETURN(DracoPrimitive e, encode_draco(piece, settings));
      if (e.points > kMaxShortIndexedVertices) {
        encoded.clear();
        break;
      }
      encoded.push_back(std::move(e));
    }
  }
  std::vector<tinygltf::Primitive> primitives;
  for (const DracoPrimitive& e : encoded) primitives.push_back(draco_primitive(model, e, material));
  model.meshes[0].primitives = std::move(primitives);
  model.extensionsUsed.push_back(kDracoExtension);
  model.extensionsRequired.push_back(kDracoExtension);
  return absl::OkStatus();
}

// Each joint node's names in Mixamo, Unity Humanoid and VRM 1.0 as node extras
// ("humanoid": {"mixamo", "unity", "vrm"}), so importers and scripts need no hand-made map.
void add_humanoid_names(tinygltf::Model& model) {
  for (int j = 0; j < kJointCount && j < static_cast<int>(model.nodes.size()); ++j) {
    const HumanoidBoneNames names = humanoid_bone_names(j);
    tinygltf::Value::Object humanoid;
    humanoid["mixamo"] = tinygltf::Value(std::string(names.mixamo));
    humanoid["unity"] = tinygltf::Value(std::string(names.unity));
    humanoid["vrm"] = tinygltf::Value(std::string(names.vrm));
    tinygltf::Value::Object extras;
    extras["humanoid"] = tinygltf::Value(humanoid);
    model.nodes[j].extras = tinygltf::Value(extras);
  }
}

// TANGENT (float, unit xyz, w = +-1) on primitive 0 of mesh 0.
void add_tangents(tinygltf::Model& model, const PrimitiveArrays& arrays) {
  model.meshes.at(0).primitives.at(0).attributes["TANGENT"] =
      append_accessor(model, arrays.tangent, TINYGLTF_TYPE_VEC4, 4, false);
}

// 32-bit index accessors whose values fit 16 bits rewritten as 16-bit ones (new views; the old
// ones are dropped by compact_buffer).
void narrow_indices(tinygltf::Model& model) {
  for (auto& mesh : model.meshes) {
    for (auto& prim : mesh.primitives) {
      if (prim.indices < 0) continue;
      tinygltf::Accessor& a = model.accessors[prim.indices];
      if (a.bufferView < 0 || a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) continue;
      const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
      const unsigned char* p =
          model.buffers[view.buffer].data.data() + view.byteOffset + a.byteOffset;
      std::vector<uint16_t> narrow(a.count);
      bool fits = true;
      for (size_t i = 0; i < a.count && fits; ++i) {
        uint32_t v;
        std::memcpy(&v, p + 4 * i, 4);
        fits = v < 65535;
        narrow[i] = static_cast<uint16_t>(v);
      }
      if (!fits) continue;
      const int target = view.target;
      a.bufferView = append_view(model, narrow.data(), narrow.size() * 2);
      model.bufferViews[a.bufferView].target = target;
      a.byteOffset = 0;
      a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    }
  }
}

// Accessors no primitive, skin or animation refers to (a primitive's data replaced by its Draco
// form) removed, the references renumbered.
void compact_accessors(tinygltf::Model& model) {
  std::vector<int*> refs;
  for (auto& mesh : model.meshes)
    for (auto& prim : mesh.primitives) {
      for (auto& [name, index] : prim.attributes) refs.push_back(&index);
      if (prim.indices >= 0) refs.push_back(&prim.indices);
    }
  for (auto& skin : model.skins)
    if (skin.inverseBindMatrices >= 0) refs.push_back(&skin.inverseBindMatrices);
  for (auto& anim : model.animations)
    for (auto& sampler : anim.samplers) {
      refs.push_back(&sampler.input);
      refs.push_back(&sampler.output);
    }
  std::vector<int> remap(model.accessors.size(), -1);
  for (int* r : refs) remap[*r] = 0;
  std::vector<tinygltf::Accessor> kept;
  for (size_t i = 0; i < model.accessors.size(); ++i) {
    if (remap[i] < 0) continue;
    remap[i] = static_cast<int>(kept.size());
    kept.push_back(model.accessors[i]);
  }
  for (int* r : refs) *r = remap[*r];
  model.accessors = std::move(kept);
}

// Buffer 0 rebuilt from the views still referenced (by accessors, images, Draco primitives), in
// their order, 4-byte aligned.
void compact_buffer(tinygltf::Model& model) {
  compact_accessors(model);
  std::vector<int*> refs;
  for (auto& a : model.accessors)
    if (a.bufferView >= 0) refs.push_back(&a.bufferView);
  for (auto& im : model.images)
    if (im.bufferView >= 0) refs.push_back(&im.bufferView);
  std::vector<tinygltf::Value*> draco_refs;
  for (auto& mesh : model.meshes)
    for (auto& prim : mesh.primitives) {
      const auto it = prim.extensions.find(kDracoExtension);
      if (it == prim.extensions.end()) continue;
      auto& obj = it->second.Get<tinygltf::Value::Object>();
      draco_refs.push_back(&obj.at("bufferView"));
    }
  std::vector<int> used(model.bufferViews.size(), 0);
  for (int* r : refs) used[*r] = 1;
  for (tinygltf::Value* v : draco_refs) used[v->GetNumberAsInt()] = 1;
  std::vector<int> remap(model.bufferViews.size(), -1);
  std::vector<tinygltf::BufferView> views;
  std::vector<unsigned char> data;
  const auto& old = model.buffers[0].data;
  for (size_t i = 0; i < model.bufferViews.size(); ++i) {
    if (!used[i]) continue;
    tinygltf::BufferView v = model.bufferViews[i];
    while (data.size() % 4) data.push_back(0);
    const size_t from = v.byteOffset;
    v.byteOffset = data.size();
    data.insert(data.end(), old.begin() + from, old.begin() + from + v.byteLength);
    remap[i] = static_cast<int>(views.size());
    views.push_back(v);
  }
  for (int* r : refs) *r = remap[*r];
  for (tinygltf::Value* v : draco_refs) *v = tinygltf::Value(remap[v->GetNumberAsInt()]);
  model.bufferViews = std::move(views);
  model.buffers[0].data = std::move(data);
}

// The normal map as the material's normalTexture, baked now unless the settings bring it.
Status add_normal_texture(tinygltf::Model& model, const TriangleMesh& control,
                          const DisplacementImage* displacement,
                          const GlbExportSettings& settings) {
  BakedNormalMap own;
  const BakedNormalMap* baked = settings.baked_normal_map;
  if (!baked) {
    if (!displacement) return absl::InternalError("a normal map needs a displacement image");
    SCANRIG_ASSIGN_OR_RETURN(
        own, bake_control_normal_map(control, *displacement, settings.normal_map_settings));
    baked = &own;
  }
  model.materials.at(0).normalTexture.index = add_texture(model, "normal", baked->png, true);
  model.materials.at(0).normalTexture.texCoord = 0;
  return absl::OkStatus();
}

// A level ready for write_rigged_glb, and its corner tangents: each vertex gets the control
// surface's interpolated normal nc (normalised) and each corner the control's interpolated
// MikkTSpace tangent, so the control's normal map applies to the level unchanged (the level's
// shape carries the detail's silhouette, the map its shading). Corners with the same position
// and the same chart point share a UV (the reconstruction gives each control face its own grid).
struct LevelForGlb {
  TriangleMesh mesh;
  std::vector<Tangent> corner_tangents;
};

StatusOr<LevelForGlb> level_for_glb(const TriangleMesh& control, const ReconstructedMesh& level) {
  const TriangleMesh& lm = level.mesh;
  const int64_t per = control.face_count() > 0 ? lm.face_count() / control.face_count() : 0;
  int64_t n = 1;
  while (n * n < per) n *= 2;
  if (per < 1 || n * n != per || lm.face_count() != per * control.face_count() ||
      lm.uv_faces.size() != lm.faces.size() || level.binding.size() != lm.positions.size()) {
    return absl::InvalidArgumentError(
        "the level is not a uniform subdivision of the control mesh with a chart and a binding");
  }
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(control));
  SCANRIG_ASSIGN_OR_RETURN(const CornerTangents ct, corner_tangents(control, normals));
  LevelForGlb out;
  out.mesh.positions = lm.positions;
  out.mesh.faces = lm.faces;
  out.mesh.normals.resize(lm.positions.size());
  for (size_t v = 0; v < lm.positions.size(); ++v) {
    const NormalVolumeCoordinates& c = level.binding[v];
    Vec3 pc, nc;
    control_point_and_normal(control, normals, c.face, c.a, c.b, &pc, &nc);
    out.mesh.normals[v] = normalized(nc);
  }
  SCANRIG_ASSIGN_OR_RETURN(out.mesh.skin, level_skin(control, level.binding));
  // (position, chart point to 1e-9) -> UV index; the chart point hashed with the position.
  struct KeyHash {
    size_t operator()(const std::tuple<int32_t, int64_t, int64_t>& k) const {
      const auto [p, u, v] = k;
      return std::hash<int64_t>()((int64_t(p) * 1000003 + u) * 1000003 + v);
    }
  };
  std::unordered_map<std::tuple<int32_t, int64_t, int64_t>, int32_t, KeyHash> uv_of;
  uv_of.reserve(3 * lm.faces.size() / 2);
  out.mesh.uv_faces.resize(lm.faces.size());
  out.corner_tangents.resize(3 * lm.faces.size());
  std::vector<ChartTriangle> charts(control.faces.size());
  for (int32_t f = 0; f < control.face_count(); ++f) charts[f] = ChartTriangle::of(control, f);
  for (size_t f = 0; f < lm.faces.size(); ++f) {
    const int32_t cf = static_cast<int32_t>(f / per);
    const Tangent* t = &ct.tangents[3 * size_t(cf)];
    for (int k = 0; k < 3; ++k) {
      const Vec2 uv = lm.uvs[lm.uv_faces[f][k]];
      const int32_t p = lm.faces[f][k];
      const auto key = std::make_tuple(p, std::llround(uv.x * 1e9), std::llround(uv.y * 1e9));
      const auto [it, inserted] = uv_of.try_emplace(key, static_cast<int32_t>(out.mesh.uvs.size()));
      if (inserted) out.mesh.uvs.push_back(uv);
      out.mesh.uv_faces[f][k] = it->second;
      const Vec2 ab = charts[cf].valid ? charts[cf].barycentrics(uv) : Vec2{1.0 / 3, 1.0 / 3};
      const double c = 1.0 - ab.x - ab.y;
      const Vec3 tangent = ab.x * t[0].direction + ab.y * t[1].direction + c * t[2].direction;
      const Vec3 nn = out.mesh.normals[p];
      Vec3 ortho = normalized(tangent - dot(tangent, nn) * nn);
      if (!is_finite(ortho) || squared_norm(ortho) == 0) ortho = t[0].direction;
      out.corner_tangents[3 * f + k] = {ortho, t[0].handedness};
    }
  }
  return out;
}

}  // namespace

Status DracoLevelSettings::validate() const {
  if (position_bits < 8 || position_bits > 30) {
    return absl::InvalidArgumentError("position_bits must be in [8, 30]");
  }
  if (normal_bits < 4 || normal_bits > 30) {
    return absl::InvalidArgumentError("normal_bits must be in [4, 30]");
  }
  if (texcoord_bits < 8 || texcoord_bits > 30) {
    return absl::InvalidArgumentError("texcoord_bits must be in [8, 30]");
  }
  if (speed < 0 || speed > 10) return absl::InvalidArgumentError("speed must be in [0, 10]");
  return absl::OkStatus();
}

StatusOr<std::vector<SkinInfluences>> level_skin(
    const TriangleMesh& control, const std::vector<NormalVolumeCoordinates>& binding) {
  if (!control.has_skin()) return absl::FailedPreconditionError("the control mesh has no skin");
  std::vector<SkinInfluences> out(binding.size());
  for (size_t i = 0; i < binding.size(); ++i) {
    const NormalVolumeCoordinates& c = binding[i];
    if (c.face < 0 || c.face >= control.face_count()) {
      return absl::InvalidArgumentError(
          absl::StrCat("vertex ", i, " is bound to face ", c.face, ", outside the control mesh"));
    }
    std::array<double, kJointCount> acc{};
    const double bary[3] = {c.a, c.b, 1.0 - c.a - c.b};
    for (int k = 0; k < 3; ++k) {
      const SkinInfluences& s = control.skin[control.faces[c.face][k]];
      for (int m = 0; m < SkinInfluences::kMaxInfluences; ++m) {
        if (s.weight[m] == 0) continue;
        if (s.bone[m] < 0 || s.bone[m] >= kJointCount) {
          return absl::InvalidArgumentError("a control vertex's bone is outside the skeleton");
        }
        acc[s.bone[m]] += std::max(0.0, bary[k]) * s.weight[m];
      }
    }
    // The four largest, renormalised.
    SkinInfluences& o = out[i];
    double sum = 0;
    for (int m = 0; m < SkinInfluences::kMaxInfluences; ++m) {
      const auto best = std::max_element(acc.begin(), acc.end());
      if (*best <= 0) break;
      o.bone[m] = static_cast<int32_t>(best - acc.begin());
      o.weight[m] = *best;
      sum += *best;
      *best = 0;
    }
    if (sum <= 0) return absl::InvalidArgumentError(absl::StrCat("vertex ", i, " has no weight"));
    for (double& w : o.weight) w /= sum;
  }
  return out;
}

Status export_level_glb(const TriangleMesh& control, const Skeleton& skeleton,
                        const ReconstructedMesh& level, const DisplacementImage* displacement,
                        const LevelGlbPaths& paths, const GlbExportSettings& settings,
                        const DracoLevelSettings& draco, const GlbAnimation* animation) {
  if (!paths.draco.empty()) SCANRIG_RETURN_IF_ERROR(draco.validate());
  if (paths.plain.empty() && paths.draco.empty()) {
    return absl::InvalidArgumentError("a level export needs a plain or a Draco path");
  }
  if (!control.has_skin()) {
    return absl::FailedPreconditionError("the control mesh has no skin: a level needs its weights");
  }
  if (level.mesh.faces.empty()) return absl::InvalidArgumentError("the level has no faces");
  if (settings.normal_map && !displacement && !settings.baked_normal_map) {
    return absl::InvalidArgumentError("a level's normal map needs the displacement image");
  }
  SCANRIG_ASSIGN_OR_RETURN(const LevelForGlb glb_level, level_for_glb(control, level));
  RiggedGlbOptions options;
  options.mesh_name = settings.mesh_name;
  options.generator = settings.generator;
  const std::string& scratch = paths.plain.empty() ? paths.draco : paths.plain;
  SCANRIG_ASSIGN_OR_RETURN(const GlbVertexMap map,
                           write_rigged_glb(glb_level.mesh, skeleton, scratch, options));
  SCANRIG_ASSIGN_OR_RETURN(tinygltf::Model model, read_glb_model(scratch));
  add_material(model);
  add_humanoid_names(model);
  int root_node = -1;
  const double floor_y = floor_height(control, settings);
  if (settings.root_bone) {
    SCANRIG_ASSIGN_OR_RETURN(root_node, add_root_bone(model, skeleton, floor_y));
  }
  if (settings.normal_map) {
    SCANRIG_RETURN_IF_ERROR(add_normal_texture(model, control, displacement, settings));
  }
  if (animation) {
    SCANRIG_RETURN_IF_ERROR(
        add_animation(model, skeleton, *animation, root_node, floor_y, settings.rest_rotations));
  }
  const PrimitiveArrays arrays = primitive_arrays(glb_level.mesh, glb_level.corner_tangents, map);
  if (!paths.draco.empty()) {
    tinygltf::Model compressed = model;
    SCANRIG_RETURN_IF_ERROR(compress_primitive(compressed, arrays, draco));
    // The layer uncompressed beside the Draco primitives (the extension is per primitive).
    if (settings.residual_layer) {
      SCANRIG_RETURN_IF_ERROR(add_layer_primitive(compressed, *settings.residual_layer));
    }
    narrow_indices(compressed);
    compact_buffer(compressed);
    SCANRIG_RETURN_IF_ERROR(write_glb_model(compressed, paths.draco));
  }
  if (paths.plain.empty()) return absl::OkStatus();
  add_tangents(model, arrays);
  if (settings.residual_layer) {
    SCANRIG_RETURN_IF_ERROR(add_layer_primitive(model, *settings.residual_layer));
  }
  narrow_indices(model);
  compact_buffer(model);
  return write_glb_model(model, paths.plain);
}

Status export_rigged_glb(const TriangleMesh& control, const Skeleton& skeleton,
                         const DisplacementImage* displacement, const GlbAnimation* animation,
                         const std::string& path, const GlbExportSettings& settings) {
  if (!control.has_skin()) {
    return absl::FailedPreconditionError(
        "the control mesh has no skin: a rigged export needs bone weights");
  }
  RiggedGlbOptions options;
  options.mesh_name = settings.mesh_name;
  options.generator = settings.generator;
  const bool normal_map = displacement && settings.normal_map;
  TriangleMesh with_normals;
  if (normal_map) {
    SCANRIG_RETURN_IF_ERROR(settings.normal_map_settings.validate());
    with_normals = control;
    SCANRIG_ASSIGN_OR_RETURN(with_normals.normals, control_vertex_normals(control));
  }
  const TriangleMesh& mesh = normal_map ? with_normals : control;
  SCANRIG_ASSIGN_OR_RETURN(const GlbVertexMap map, write_rigged_glb(mesh, skeleton, path, options));
  SCANRIG_ASSIGN_OR_RETURN(tinygltf::Model model, read_glb_model(path));
  add_material(model);
  add_humanoid_names(model);
  if (displacement) {
    SCANRIG_RETURN_IF_ERROR(add_displacement(model, *displacement, settings.displacement_png));
  }
  if (normal_map) {
    SCANRIG_RETURN_IF_ERROR(add_normal_texture(model, mesh, displacement, settings));
    SCANRIG_ASSIGN_OR_RETURN(const CornerTangents tangents, corner_tangents(mesh, mesh.normals));
    add_tangents(model, primitive_arrays(mesh, tangents.tangents, map));
  }
  int root_node = -1;
  const double floor_y = floor_height(control, settings);
  if (settings.root_bone) {
    SCANRIG_ASSIGN_OR_RETURN(root_node, add_root_bone(model, skeleton, floor_y));
  }
  if (animation) {
    SCANRIG_RETURN_IF_ERROR(
        add_animation(model, skeleton, *animation, root_node, floor_y, settings.rest_rotations));
  }
  if (settings.residual_layer) {
    SCANRIG_RETURN_IF_ERROR(add_layer_primitive(model, *settings.residual_layer));
  }
  narrow_indices(model);
  compact_buffer(model);
  return write_glb_model(model, path);
}

}  // namespace scanrig
