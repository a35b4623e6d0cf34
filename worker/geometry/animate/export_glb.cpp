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
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "map/image_io.h"
#include "mesh/measure.h"
#include "model/template_io.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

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

std::vector<unsigned char> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
}

StatusOr<std::vector<unsigned char>> png_bytes(const DisplacementImage& image,
                                               const std::string& near_path,
                                               const std::string& existing_png) {
  if (!existing_png.empty()) {
    std::vector<unsigned char> bytes = file_bytes(existing_png);
    static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (bytes.size() < 24 || !std::equal(kSignature, kSignature + 8, bytes.begin())) {
      return absl::InvalidArgumentError(
          absl::StrCat("displacement_png_path '", existing_png, "' is not a PNG file"));
    }
    // The IHDR chunk comes first: big-endian width and height at bytes 16 and 20.
    auto be32 = [&](size_t at) {
      return (uint32_t(bytes[at]) << 24) | (uint32_t(bytes[at + 1]) << 16) |
             (uint32_t(bytes[at + 2]) << 8) | uint32_t(bytes[at + 3]);
    };
    if (be32(16) != uint32_t(image.width) || be32(20) != uint32_t(image.height)) {
      return absl::InvalidArgumentError(
          absl::StrCat("displacement_png_path '", existing_png, "' is ", be32(16), " x ", be32(20),
                       ", the displacement image ", image.width, " x ", image.height));
    }
    return bytes;
  }
  const std::string tmp = absl::StrCat(near_path, ".displacement.tmp.png");
  SCANRIG_RETURN_IF_ERROR(write_displacement_image(tmp, image));
  std::vector<unsigned char> bytes = file_bytes(tmp);
  std::error_code ec;
  fs::remove(tmp, ec);
  if (bytes.empty()) return absl::InternalError("the displacement PNG came out empty");
  return bytes;
}

Status add_displacement(tinygltf::Model& model, const DisplacementImage& image,
                        const std::string& path, const std::string& existing_png) {
  if (image.empty() || image.d_m.size() != size_t(image.width) * image.height) {
    return absl::InvalidArgumentError("the displacement image is empty or its size is wrong");
  }
  DisplacementImage quantised = image;
  quantise(quantised);  // the PNG's offset and scale, which the extension must carry
  SCANRIG_ASSIGN_OR_RETURN(const auto bytes, png_bytes(image, path, existing_png));
  tinygltf::Image gimage;
  gimage.name = "displacement";
  gimage.mimeType = "image/png";
  gimage.bufferView = append_view(model, bytes.data(), bytes.size());
  model.images.push_back(gimage);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.wrapS = sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.name = "displacement";
  texture.source = static_cast<int>(model.images.size()) - 1;
  texture.sampler = static_cast<int>(model.samplers.size()) - 1;
  model.textures.push_back(texture);

  tinygltf::Value::Object tex;
  tex["index"] = tinygltf::Value(static_cast<int>(model.textures.size()) - 1);
  tex["texCoord"] = tinygltf::Value(0);
  tinygltf::Value::Object ext;
  ext["texture"] = tinygltf::Value(tex);
  // d = offset + scale * s, s the texel's first channel normalised to [0, 1] (q / 65535).
  ext["offset"] = tinygltf::Value(quantised.offset_m);
  ext["scale"] = tinygltf::Value(quantised.scale_m * 65535.0);
  ext["quantisationError"] = tinygltf::Value(quantised.quantisation_error_m);
  tinygltf::Material material;
  material.name = "control_surface";
  material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.82, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  material.extensions[kDisplacementExtension] = tinygltf::Value(ext);
  model.materials.push_back(material);
  for (auto& mesh : model.meshes)
    for (auto& prim : mesh.primitives) prim.material = static_cast<int>(model.materials.size()) - 1;
  model.extensionsUsed.push_back(kDisplacementExtension);
  return absl::OkStatus();
}

Status add_animation(tinygltf::Model& model, const Skeleton& skeleton,
                     const GlbAnimation& animation) {
  if (animation.poses.empty()) return absl::InvalidArgumentError("the animation has no frames");
  if (!(animation.frame_time_s > 0) || !std::isfinite(animation.frame_time_s)) {
    return absl::InvalidArgumentError("the animation's frame time must be positive");
  }
  const size_t frames = animation.poses.size();
  std::vector<float> times(frames);
  for (size_t f = 0; f < frames; ++f) times[f] = static_cast<float>(f * animation.frame_time_s);
  std::vector<std::vector<float>> rotations(kJointCount, std::vector<float>(4 * frames));
  std::vector<float> root_translation(3 * frames);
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
      const Eigen::Quaterniond q =
          angle < 1e-14 ? Eigen::Quaterniond::Identity()
                        : Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega / angle));
      float* out = &rotations[j][4 * f];
      out[0] = float(q.x()), out[1] = float(q.y()), out[2] = float(q.z()), out[3] = float(q.w());
    }
    const Vec3 t = skeleton.joints[kRoot].rest_position + pose.root_translation;
    if (!is_finite(t)) return absl::InvalidArgumentError("a root translation is not finite");
    root_translation[3 * f] = float(t.x);
    root_translation[3 * f + 1] = float(t.y);
    root_translation[3 * f + 2] = float(t.z);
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
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  const std::string data = glb.str();
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write '", path, "'"));
  return absl::OkStatus();
}

// One level as a Draco buffer plus the glTF accessors of its decompressed data.
struct DracoPrimitive {
  std::string bytes;
  int64_t points = 0, faces = 0;
  std::map<std::string, int> unique_ids;  // glTF attribute name -> Draco attribute id
};

StatusOr<DracoPrimitive> encode_level(const TriangleMesh& mesh, const DracoLevelSettings& s) {
  const auto n = static_cast<uint32_t>(mesh.vertex_count());
  draco::Mesh dm;
  dm.set_num_points(n);
  auto add = [&](draco::GeometryAttribute::Type type, int components, draco::DataType dt,
                 int bytes) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, static_cast<uint8_t>(components), dt, false, bytes * components, 0);
    return dm.attribute(dm.AddAttribute(ga, /*identity_mapping=*/true, n));
  };
  DracoPrimitive out;
  draco::PointAttribute* pos = add(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, 4);
  out.unique_ids["POSITION"] = static_cast<int>(pos->unique_id());
  draco::PointAttribute* nrm = nullptr;
  if (mesh.has_normals()) {
    nrm = add(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32, 4);
    out.unique_ids["NORMAL"] = static_cast<int>(nrm->unique_id());
  }
  // Joints and weights as bytes (17 joints; weights as normalised 8-bit, summing to 255
  // exactly): a quarter of float weights, and the rounding (< 0.2 %) is below what skinning shows.
  draco::PointAttribute* joints = add(draco::GeometryAttribute::GENERIC, 4, draco::DT_UINT8, 1);
  out.unique_ids["JOINTS_0"] = static_cast<int>(joints->unique_id());
  draco::PointAttribute* weights = add(draco::GeometryAttribute::GENERIC, 4, draco::DT_UINT8, 1);
  out.unique_ids["WEIGHTS_0"] = static_cast<int>(weights->unique_id());
  for (uint32_t i = 0; i < n; ++i) {
    const draco::AttributeValueIndex v(i);
    const Vec3 p = mesh.positions[i];
    const float pf[3] = {float(p.x), float(p.y), float(p.z)};
    pos->SetAttributeValue(v, pf);
    if (nrm) {
      const Vec3 q = mesh.normals[i];
      const float nf[3] = {float(q.x), float(q.y), float(q.z)};
      nrm->SetAttributeValue(v, nf);
    }
    const SkinInfluences& sk = mesh.skin[i];
    uint8_t j[4], w[4];
    double sum = 0;
    for (int k = 0; k < 4; ++k) sum += std::max(0.0, sk.weight[k]);
    int total = 0, largest = 0;
    for (int k = 0; k < 4; ++k) {
      const double x = sum > 0 ? std::max(0.0, sk.weight[k]) / sum : (k == 0 ? 1.0 : 0.0);
      j[k] = static_cast<uint8_t>(x > 0 ? sk.bone[k] : 0);
      w[k] = static_cast<uint8_t>(std::lround(255.0 * x));
      total += w[k];
      if (w[k] > w[largest]) largest = k;
    }
    w[largest] = static_cast<uint8_t>(w[largest] + 255 - total);  // rounding onto the largest
    joints->SetAttributeValue(v, j);
    weights->SetAttributeValue(v, w);
  }
  dm.SetNumFaces(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k)
      face[k] = draco::PointIndex(static_cast<uint32_t>(mesh.faces[f][k]));
    dm.SetFace(draco::FaceIndex(static_cast<uint32_t>(f)), face);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, s.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, s.normal_bits);
  enc.SetSpeedOptions(s.speed, s.speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  if (const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer); !st.ok()) {
    return absl::InternalError(absl::StrCat("Draco encoding of a level failed: ", st.error_msg()));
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
        absl::StrCat("a Draco level does not decode: ", decoded.status().error_msg()));
  }
  out.points = decoded.value()->num_points();
  out.faces = decoded.value()->num_faces();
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

}  // namespace

Status DracoLevelSettings::validate() const {
  if (position_bits < 8 || position_bits > 30) {
    return absl::InvalidArgumentError("position_bits must be in [8, 30]");
  }
  if (normal_bits < 4 || normal_bits > 30) {
    return absl::InvalidArgumentError("normal_bits must be in [4, 30]");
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

Status export_draco_levels_glb(const TriangleMesh& control, const Skeleton& skeleton,
                               const std::vector<GlbLevel>& levels, const std::string& path,
                               const GlbExportSettings& settings, const DracoLevelSettings& draco) {
  SCANRIG_RETURN_IF_ERROR(draco.validate());
  for (const GlbLevel& level : levels) {
    if (!level.mesh || level.mesh->faces.empty() || !level.mesh->has_skin() ||
        level.mesh->skin.size() != level.mesh->positions.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("level '", level.name, "' has no faces or no skin"));
    }
    for (const SkinInfluences& s : level.mesh->skin) {
      for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
        if (s.weight[k] > 0 && (s.bone[k] < 0 || s.bone[k] >= kJointCount)) {
          return absl::InvalidArgumentError(
              absl::StrCat("level '", level.name, "' has a bone outside the skeleton"));
        }
      }
    }
  }
  SCANRIG_RETURN_IF_ERROR(export_rigged_glb(control, skeleton, nullptr, nullptr, path, settings));
  SCANRIG_ASSIGN_OR_RETURN(tinygltf::Model model, read_glb_model(path));
  if (model.skins.size() != 1 || model.scenes.empty()) {
    return absl::InternalError("the rigged glb is expected to have one skin and a scene");
  }
  for (const GlbLevel& level : levels) {
    SCANRIG_ASSIGN_OR_RETURN(const DracoPrimitive encoded, encode_level(*level.mesh, draco));
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    const int pos = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                         encoded.points);
    const Bounds b = compute_bounds(*level.mesh);  // POSITION needs min and max
    model.accessors[pos].minValues = {b.min.x, b.min.y, b.min.z};
    model.accessors[pos].maxValues = {b.max.x, b.max.y, b.max.z};
    prim.attributes["POSITION"] = pos;
    if (encoded.unique_ids.count("NORMAL")) {
      prim.attributes["NORMAL"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                       TINYGLTF_TYPE_VEC3, encoded.points);
    }
    prim.attributes["JOINTS_0"] = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                                       TINYGLTF_TYPE_VEC4, encoded.points);
    const int weights = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                             TINYGLTF_TYPE_VEC4, encoded.points);
    model.accessors[weights].normalized = true;
    prim.attributes["WEIGHTS_0"] = weights;
    prim.indices = add_decoded_accessor(model, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                        TINYGLTF_TYPE_SCALAR, 3 * encoded.faces);
    tinygltf::Value::Object attributes;
    for (const auto& [name, id] : encoded.unique_ids) attributes[name] = tinygltf::Value(id);
    tinygltf::Value::Object ext;
    ext["bufferView"] =
        tinygltf::Value(append_view(model, encoded.bytes.data(), encoded.bytes.size()));
    ext["attributes"] = tinygltf::Value(attributes);
    prim.extensions[kDracoExtension] = tinygltf::Value(ext);
    tinygltf::Mesh mesh;
    mesh.name = level.name;
    mesh.primitives.push_back(prim);
    model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = level.name;
    node.mesh = static_cast<int>(model.meshes.size()) - 1;
    node.skin = 0;
    model.nodes.push_back(node);
    model.scenes[0].nodes.push_back(static_cast<int>(model.nodes.size()) - 1);
  }
  if (!levels.empty()) {
    model.extensionsUsed.push_back(kDracoExtension);
    model.extensionsRequired.push_back(kDracoExtension);
  }
  return write_glb_model(model, path);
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
  SCANRIG_ASSIGN_OR_RETURN(const GlbVertexMap map,
                           write_rigged_glb(control, skeleton, path, options));
  (void)map;
  if (!displacement && !animation) return absl::OkStatus();

  SCANRIG_ASSIGN_OR_RETURN(tinygltf::Model model, read_glb_model(path));
  if (displacement) {
    SCANRIG_RETURN_IF_ERROR(
        add_displacement(model, *displacement, path, settings.displacement_png_path));
  }
  if (animation) SCANRIG_RETURN_IF_ERROR(add_animation(model, skeleton, *animation));
  return write_glb_model(model, path);
}

}  // namespace scanrig
