#include "model/makehuman_import.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"
#include "mesh/normals.h"
#include "mesh/subdivide.h"
#include "mesh/topology.h"
#include "mesh/triangle_geometry.h"
#include "model/anatomical_dofs.h"
#include "model/landmarks.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDmToM = 0.1;
/// The MakeHuman default body is 16.66 dm tall; face search windows below are for that height
/// and scale with the imported body's height.
constexpr double kReferenceHeightDm = 16.66;

StatusOr<std::string> read_file(const fs::path& path, int64_t cap) {
  const StatusOr<std::string> bytes = scanrig::read_file(path.string(), cap);
  if (!bytes.ok()) return annotate(bytes.status(), "makehuman");
  return bytes;
}

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string t;
  while (is >> t) out.push_back(t);
  return out;
}

bool parse_double(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(*v);
}
bool parse_int(const std::string& s, int64_t* v) {
  char* end = nullptr;
  *v = std::strtoll(s.c_str(), &end, 10);
  return end != s.c_str() && (*end == '\0' || *end == '/');
}

struct Obj {
  std::vector<Vec3> positions;
  std::vector<std::vector<int32_t>> faces;  // 0-based position indices
  std::vector<std::string> face_group;
};

StatusOr<Obj> parse_obj(const std::string& text, const std::string& name) {
  Obj obj;
  std::istringstream in(text);
  std::string line, group;
  int64_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.size() < 2) continue;
    const auto where = [&] { return absl::StrCat("makehuman: ", name, " line ", line_no, ": "); };
    if (line[0] == 'v' && line[1] == ' ') {
      const auto t = split_ws(line);
      Vec3 p;
      if (t.size() < 4 || !parse_double(t[1], &p.x) || !parse_double(t[2], &p.y) ||
          !parse_double(t[3], &p.z))
        return absl::InvalidArgumentError(where() + "a vertex needs three finite numbers");
      obj.positions.push_back(p);
    } else if (line[0] == 'g' && line[1] == ' ') {
      const auto t = split_ws(line);
      group = t.size() > 1 ? t[1] : "";
    } else if (line[0] == 'f' && line[1] == ' ') {
      const auto t = split_ws(line);
      std::vector<int32_t> face;
      for (size_t k = 1; k < t.size(); ++k) {
        int64_t v;
        if (!parse_int(t[k], &v) || v < 1 || v > static_cast<int64_t>(obj.positions.size()))
          return absl::InvalidArgumentError(where() + "face index '" + t[k] + "' is invalid");
        face.push_back(static_cast<int32_t>(v - 1));
      }
      if (face.size() < 3) return absl::InvalidArgumentError(where() + "face with < 3 corners");
      obj.faces.push_back(std::move(face));
      obj.face_group.push_back(group);
    }
  }
  if (obj.positions.empty() || obj.faces.empty())
    return absl::InvalidArgumentError("makehuman: " + name + " has no vertices or faces");
  return obj;
}

struct ProxyRow {
  std::array<int32_t, 3> base{0, 0, 0};
  std::array<double, 3> weight{1, 0, 0};
  Vec3 offset;
};

// The .proxy binding: rows after "verts 0", x/y/z_scale reference pairs in the header.
StatusOr<std::vector<ProxyRow>> parse_proxy(const std::string& text, const std::string& name,
                                            const std::vector<Vec3>& base, Vec3* scale) {
  std::vector<ProxyRow> rows;
  std::istringstream in(text);
  std::string line;
  bool in_verts = false;
  int64_t line_no = 0;
  *scale = {1, 1, 1};
  const int32_t nb = static_cast<int32_t>(base.size());
  while (std::getline(in, line)) {
    ++line_no;
    const auto t = split_ws(line);
    if (t.empty() || t[0][0] == '#') continue;
    const auto where = [&] { return absl::StrCat("makehuman: ", name, " line ", line_no, ": "); };
    if (t[0] == "x_scale" || t[0] == "y_scale" || t[0] == "z_scale") {
      int64_t a, b;
      double d;
      if (t.size() != 4 || !parse_int(t[1], &a) || !parse_int(t[2], &b) ||
          !parse_double(t[3], &d) || a < 0 || b < 0 || a >= nb || b >= nb || !(d > 0))
        return absl::InvalidArgumentError(where() + t[0] + " needs two base vertices and a length");
      const int axis = t[0][0] - 'x';
      (*scale)[axis] = std::abs(base[a][axis] - base[b][axis]) / d;
      continue;
    }
    if (t[0] == "verts") {
      in_verts = true;
      continue;
    }
    if (!in_verts) continue;
    int64_t first;
    if (!parse_int(t[0], &first)) {
      in_verts = false;  // the next section (e.g. delete_verts)
      continue;
    }
    ProxyRow row;
    if (t.size() == 1) {
      if (first < 0 || first >= nb)
        return absl::InvalidArgumentError(where() + "base vertex out of range");
      row.base = {static_cast<int32_t>(first), 0, 0};
    } else if (t.size() == 9) {
      for (int k = 0; k < 3; ++k) {
        int64_t v;
        if (!parse_int(t[k], &v) || v < 0 || v >= nb || !parse_double(t[3 + k], &row.weight[k]) ||
            !parse_double(t[6 + k], &row.offset[k]))
          return absl::InvalidArgumentError(where() +
                                            "a binding row needs 3 base vertices in range, "
                                            "3 weights and 3 offsets");
        row.base[k] = static_cast<int32_t>(v);
      }
    } else {
      return absl::InvalidArgumentError(where() + "a binding row has 1 or 9 numbers");
    }
    rows.push_back(row);
  }
  if (rows.empty()) return absl::InvalidArgumentError("makehuman: " + name + " binds no vertex");
  return rows;
}

// Which of our 17 joints drives a MakeHuman bone ("upperarm02.L" -> kLShoulder).
int segment_of_bone(const std::string& bone) {
  const bool left = bone.size() > 2 && bone.substr(bone.size() - 2) == ".L";
  const bool right = bone.size() > 2 && bone.substr(bone.size() - 2) == ".R";
  const std::string base = (left || right) ? bone.substr(0, bone.size() - 2) : bone;
  auto starts = [&](const char* p) { return base.rfind(p, 0) == 0; };
  auto sided = [&](int l, int r) { return left ? l : (right ? r : -1); };
  if (base == "root" || base == "spine05" || base == "spine04" || base == "spine03" ||
      base == "pelvis")
    return kRoot;
  if (base == "spine02" || base == "spine01" || base == "neck01" || base == "neck02" ||
      base == "breast")
    return kVl1;
  if (base == "neck03" || base == "head" || base == "jaw" || starts("eye") || starts("levator") ||
      starts("oris") || starts("oculi") || starts("orbicularis") || starts("risorius") ||
      starts("special") || starts("temporalis") || starts("tongue"))
    return kSkullbase;
  if (base == "clavicle" || base == "shoulder01")
    return sided(kLSternoclavicular, kRSternoclavicular);
  if (starts("upperarm")) return sided(kLShoulder, kRShoulder);
  if (starts("lowerarm")) return sided(kLElbow, kRElbow);
  if (base == "wrist" || starts("metacarpal") || starts("finger")) return sided(kLWrist, kRWrist);
  if (starts("upperleg")) return sided(kLHip, kRHip);
  if (starts("lowerleg")) return sided(kLKnee, kRKnee);
  if (base == "foot" || starts("toe")) return sided(kLAnkle, kRAnkle);
  return -1;
}

// The bone whose head joint is our joint centre.
const char* joint_bone(int joint) {
  switch (joint) {
    case kRoot:
      return "spine05";  // its head is where the pelvis bones branch: the pelvis centre
    case kVl1:
      return "spine02";  // between the lumbar (spine03) and thoracic bones
    case kSkullbase:
      return "head";
    case kLSternoclavicular:
      return "clavicle.L";
    case kRSternoclavicular:
      return "clavicle.R";
    case kLShoulder:
      return "upperarm01.L";
    case kRShoulder:
      return "upperarm01.R";
    case kLElbow:
      return "lowerarm01.L";
    case kRElbow:
      return "lowerarm01.R";
    case kLWrist:
      return "wrist.L";
    case kRWrist:
      return "wrist.R";
    case kLHip:
      return "upperleg01.L";
    case kRHip:
      return "upperleg01.R";
    case kLKnee:
      return "lowerleg01.L";
    case kRKnee:
      return "lowerleg01.R";
    case kLAnkle:
      return "foot.L";
    case kRAnkle:
      return "foot.R";
  }
  return "";
}

struct Skel {
  std::map<std::string, std::vector<int32_t>> joints;
  std::map<std::string, std::pair<std::string, std::string>> bones;  // head, tail joint names
};

StatusOr<Skel> parse_mhskel(const std::string& text, int32_t base_count) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("bones") || !j.contains("joints") ||
      !j["bones"].is_object() || !j["joints"].is_object())
    return absl::InvalidArgumentError(
        "makehuman: default.mhskel is not a skeleton JSON with 'bones' and 'joints' objects");
  Skel s;
  for (const auto& [name, list] : j["joints"].items()) {
    if (!list.is_array() || list.empty())
      return absl::InvalidArgumentError("makehuman: default.mhskel joint '" + name +
                                        "' needs a non-empty vertex list");
    for (const json& v : list) {
      if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() >= base_count)
        return absl::InvalidArgumentError("makehuman: default.mhskel joint '" + name +
                                          "' lists a vertex outside base.obj");
      s.joints[name].push_back(v.get<int32_t>());
    }
  }
  for (const auto& [name, bone] : j["bones"].items()) {
    if (!bone.is_object() || !bone.contains("head") || !bone.contains("tail") ||
        !bone["head"].is_string() || !bone["tail"].is_string())
      return absl::InvalidArgumentError("makehuman: default.mhskel bone '" + name +
                                        "' needs string 'head' and 'tail'");
    const std::string head = bone["head"], tail = bone["tail"];
    if (!s.joints.count(head) || !s.joints.count(tail))
      return absl::InvalidArgumentError("makehuman: default.mhskel bone '" + name +
                                        "' refers to an undefined joint");
    s.bones[name] = {head, tail};
  }
  return s;
}

Vec3 mean_of(const std::vector<Vec3>& pts, const std::vector<int32_t>& idx) {
  Vec3 m;
  for (int32_t i : idx) m += pts[i];
  return m / static_cast<double>(idx.size());
}

// Boundary loops of a triangle mesh, each as a list of half-edges (a -> b) of existing faces.
std::vector<std::vector<int32_t>> hole_loops(const TriangleMesh& mesh) {
  std::map<std::pair<int32_t, int32_t>, int> directed;
  for (const Face& f : mesh.faces)
    for (int k = 0; k < 3; ++k) ++directed[{f[k], f[(k + 1) % 3]}];
  std::map<int32_t, int32_t> next;
  for (const auto& [e, c] : directed)
    if (!directed.count({e.second, e.first})) next[e.first] = e.second;
  std::vector<std::vector<int32_t>> loops;
  std::set<int32_t> used;
  for (const auto& [start, unused] : next) {
    if (used.count(start)) continue;
    std::vector<int32_t> loop;
    int32_t v = start;
    while (!used.count(v) && next.count(v)) {
      used.insert(v);
      loop.push_back(v);
      v = next[v];
    }
    loops.push_back(loop);
  }
  return loops;
}

SkinInfluences top4(const std::array<double, kJointCount>& w) {
  std::array<int, kJointCount> order;
  for (int i = 0; i < kJointCount; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return w[a] > w[b]; });
  SkinInfluences s;
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += std::max(0.0, w[order[k]]);
  for (int k = 0; k < 4; ++k) {
    const double x = std::max(0.0, w[order[k]]);
    s.bone[k] = x > 0 ? order[k] : 0;
    s.weight[k] = sum > 0 ? x / sum : (k == 0 ? 1.0 : 0.0);
  }
  return s;
}

int dominant_bone(const SkinInfluences& s) {
  int best = 0;
  for (int k = 1; k < 4; ++k)
    if (s.weight[k] > s.weight[best]) best = k;
  return s.bone[best];
}

// Closest point on the mesh as a surface landmark.
LandmarkDefinition surface_landmark(const TriangleMesh& mesh, const std::string& name, Vec3 p) {
  LandmarkDefinition d;
  d.name = name;
  d.kind = LandmarkDefinition::Kind::kSurface;
  double best = 1e300;
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    const Face& t = mesh.faces[f];
    const ClosestPointOnTriangle c =
        point_triangle_closest(p, mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
    if (c.squared_distance < best) {
      best = c.squared_distance;
      d.face = f;
      d.barycentric = c.barycentric;
    }
  }
  const double sum = d.barycentric.x + d.barycentric.y + d.barycentric.z;
  d.barycentric = d.barycentric / sum;
  return d;
}

/// One vertex's weight for each of the body's joints (segments).
using JointWeights = std::array<double, kJointCount>;

// The proxy mesh where its binding puts it on base.obj (decimetres), coincident vertices
// welded, quads split along the shorter diagonal.
struct ProxyBody {
  Obj base;                    ///< base.obj: the mesh the skeleton and the weights are defined on
  std::vector<ProxyRow> rows;  ///< the binding, one row per vertex of the proxy OBJ
  std::vector<int32_t> kept;   ///< the binding row of each welded vertex
  TriangleMesh mesh;
};

StatusOr<ProxyBody> read_proxy_body(const fs::path& dir, const MakeHumanImportSettings& settings) {
  const int64_t cap = settings.max_file_bytes;
  ProxyBody body;
  SCANRIG_ASSIGN_OR_RETURN(std::string base_text, read_file(dir / "base.obj", cap));
  SCANRIG_ASSIGN_OR_RETURN(body.base, parse_obj(base_text, "base.obj"));
  base_text.clear();
  const std::vector<Vec3>& bp = body.base.positions;
  SCANRIG_ASSIGN_OR_RETURN(std::string proxy_text,
                           read_file(dir / (settings.proxy + ".proxy"), cap));
  Vec3 offset_scale;
  std::vector<ProxyRow>& rows = body.rows;
  SCANRIG_ASSIGN_OR_RETURN(rows,
                           parse_proxy(proxy_text, settings.proxy + ".proxy", bp, &offset_scale));
  SCANRIG_ASSIGN_OR_RETURN(std::string pobj_text, read_file(dir / (settings.proxy + ".obj"), cap));
  SCANRIG_ASSIGN_OR_RETURN(Obj pobj, parse_obj(pobj_text, settings.proxy + ".obj"));
  if (pobj.positions.size() != rows.size())
    return absl::InvalidArgumentError(absl::StrCat("makehuman: ", settings.proxy, ".obj has ",
                                                   pobj.positions.size(), " vertices but ",
                                                   settings.proxy, ".proxy binds ", rows.size()));

  // Positions from the binding (the proxy OBJ's own coordinates are of a different body shape;
  // the skeleton and weights are defined on base.obj, so the binding is what agrees with them).
  std::vector<Vec3> pp(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const ProxyRow& r = rows[i];
    Vec3 p;
    for (int k = 0; k < 3; ++k) p += r.weight[k] * bp[r.base[k]];
    p +=
        Vec3{r.offset.x * offset_scale.x, r.offset.y * offset_scale.y, r.offset.z * offset_scale.z};
    pp[i] = p;
  }
  // Weld coincident vertices (UV-split copies in an OBJ, if any).
  std::vector<int32_t> weld(pp.size());
  std::map<std::array<int64_t, 3>, int32_t> by_pos;
  std::vector<int32_t>& kept = body.kept;
  for (size_t i = 0; i < pp.size(); ++i) {
    const std::array<int64_t, 3> key{std::llround(pp[i].x * 1e6), std::llround(pp[i].y * 1e6),
                                     std::llround(pp[i].z * 1e6)};
    auto [it, inserted] = by_pos.try_emplace(key, static_cast<int32_t>(kept.size()));
    if (inserted) kept.push_back(static_cast<int32_t>(i));
    weld[i] = it->second;
  }
  TriangleMesh& mesh = body.mesh;
  for (int32_t i : kept) mesh.positions.push_back(pp[i]);
  for (const auto& poly : pobj.faces) {
    std::vector<int32_t> f;
    for (int32_t v : poly) f.push_back(weld[v]);
    if (f.size() == 4) {
      // Split along the shorter diagonal.
      const double d02 = distance(mesh.positions[f[0]], mesh.positions[f[2]]);
      const double d13 = distance(mesh.positions[f[1]], mesh.positions[f[3]]);
      if (d02 <= d13) {
        mesh.faces.push_back({f[0], f[1], f[2]});
        mesh.faces.push_back({f[0], f[2], f[3]});
      } else {
        mesh.faces.push_back({f[0], f[1], f[3]});
        mesh.faces.push_back({f[1], f[2], f[3]});
      }
    } else {
      for (size_t k = 1; k + 1 < f.size(); ++k) mesh.faces.push_back({f[0], f[k], f[k + 1]});
    }
  }
  return body;
}

// Weights per proxy vertex before hole filling: every MakeHuman bone's weights merged into its
// segment, composed through the binding.
StatusOr<std::vector<JointWeights>> proxy_weights(const fs::path& dir, int64_t cap,
                                                  const ProxyBody& body) {
  const int32_t nb = static_cast<int32_t>(body.base.positions.size());
  const std::vector<ProxyRow>& rows = body.rows;
  const std::vector<int32_t>& kept = body.kept;
  const TriangleMesh& mesh = body.mesh;
  SCANRIG_ASSIGN_OR_RETURN(std::string mhw_text, read_file(dir / "default_weights.mhw", cap));
  const json mhw = json::parse(mhw_text, nullptr, false);
  mhw_text.clear();
  if (mhw.is_discarded() || !mhw.is_object() || !mhw.contains("weights") ||
      !mhw["weights"].is_object())
    return absl::InvalidArgumentError(
        "makehuman: default_weights.mhw is not a JSON object with a 'weights' object");
  std::vector<std::array<double, kJointCount>> base_w(nb);
  for (auto& w : base_w) w.fill(0);
  for (const auto& [bone, list] : mhw["weights"].items()) {
    const int seg = segment_of_bone(bone);
    if (seg < 0)
      return absl::InvalidArgumentError("makehuman: default_weights.mhw bone '" + bone +
                                        "' has no segment in the 16-segment body");
    if (!list.is_array())
      return absl::InvalidArgumentError("makehuman: weights of bone '" + bone + "' are not a list");
    for (const json& e : list) {
      if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_number() ||
          e[0].get<int64_t>() < 0 || e[0].get<int64_t>() >= nb || !(e[1].get<double>() >= 0))
        return absl::InvalidArgumentError("makehuman: weights of bone '" + bone +
                                          "' need [base vertex, weight >= 0] pairs");
      base_w[e[0].get<int32_t>()][seg] += e[1].get<double>();
    }
  }
  std::vector<std::array<double, kJointCount>> proxy_w(mesh.positions.size());
  for (size_t k = 0; k < kept.size(); ++k) {
    proxy_w[k].fill(0);
    const ProxyRow& r = rows[kept[k]];
    for (int c = 0; c < 3; ++c)
      for (int s = 0; s < kJointCount; ++s) proxy_w[k][s] += r.weight[c] * base_w[r.base[c]][s];
  }
  return proxy_w;
}

struct Hole {
  std::vector<int32_t> loop;
  int32_t centre;
  int32_t first_face;
};

struct FaceHoles {
  Hole mouth, l_eye, r_eye;
};

// Closes the eyes and the mouth with a fan around each hole's centroid (its weights the loop's
// mean), so the mesh is closed, manifold and genus 0, and tells the three holes apart.
StatusOr<FaceHoles> close_holes(const std::string& proxy, TriangleMesh* mesh_inout,
                                std::vector<JointWeights>* proxy_w_inout) {
  TriangleMesh& mesh = *mesh_inout;
  std::vector<JointWeights>& proxy_w = *proxy_w_inout;
  const auto loops = hole_loops(mesh);
  if (loops.size() != 3)
    return absl::FailedPreconditionError(absl::StrCat("makehuman: expected 3 holes in ", proxy,
                                                      " (two eyes, mouth), found ", loops.size()));
  std::vector<Hole> holes;
  for (const auto& loop : loops) {
    Vec3 c;
    std::array<double, kJointCount> w{};
    for (int32_t v : loop) {
      c += mesh.positions[v];
      for (int s = 0; s < kJointCount; ++s) w[s] += proxy_w[v][s] / loop.size();
    }
    c = c / static_cast<double>(loop.size());
    const int32_t centre = mesh.vertex_count();
    mesh.positions.push_back(c);
    proxy_w.push_back(w);
    const int32_t first_face = mesh.face_count();
    for (size_t k = 0; k < loop.size(); ++k)  // boundary half-edge a->b: fill with b->a
      mesh.faces.push_back({loop[(k + 1) % loop.size()], loop[k], centre});
    holes.push_back({loop, centre, first_face});
  }
  std::sort(holes.begin(), holes.end(),
            [](const Hole& a, const Hole& b) { return a.loop.size() > b.loop.size(); });
  FaceHoles out;
  out.mouth = holes[0];
  const bool h1_left = mesh.positions[holes[1].centre].x > mesh.positions[holes[2].centre].x;
  out.l_eye = h1_left ? holes[1] : holes[2];
  out.r_eye = h1_left ? holes[2] : holes[1];
  return out;
}

// Decimetres to metres with the feet on y = 0 (as the mannequin), x and z as MakeHuman's.
struct MetreFrame {
  Vec3 shift;
  Vec3 to_m(Vec3 p) const { return kDmToM * (p + shift); }
};

// The skeleton in metres: the 17 joint centres from the bones' head joints, the sites (head
// top, hand and toe tips), segment axes, +-30 % length bounds and the anatomical DOFs.
StatusOr<Skeleton> build_skeleton(const fs::path& dir, int64_t cap, const std::vector<Vec3>& bp,
                                  const TriangleMesh& mesh, const MetreFrame& frame) {
  auto to_m = [&](Vec3 p) { return frame.to_m(p); };
  Skeleton sk;
  SCANRIG_ASSIGN_OR_RETURN(std::string skel_text, read_file(dir / "default.mhskel", cap));
  SCANRIG_ASSIGN_OR_RETURN(Skel skel, parse_mhskel(skel_text, static_cast<int32_t>(bp.size())));
  auto joint_pos = [&](const std::string& joint) { return mean_of(bp, skel.joints.at(joint)); };
  auto bone_head = [&](const std::string& bone) -> StatusOr<Vec3> {
    auto it = skel.bones.find(bone);
    if (it == skel.bones.end())
      return absl::InvalidArgumentError("makehuman: default.mhskel has no bone '" + bone + "'");
    return joint_pos(it->second.first);
  };
  auto bone_tail = [&](const std::string& bone) -> StatusOr<Vec3> {
    auto it = skel.bones.find(bone);
    if (it == skel.bones.end())
      return absl::InvalidArgumentError("makehuman: default.mhskel has no bone '" + bone + "'");
    return joint_pos(it->second.second);
  };
  std::array<Vec3, kJointCount> joints_dm;
  for (int j = 0; j < kJointCount; ++j) {
    SCANRIG_ASSIGN_OR_RETURN(joints_dm[j], bone_head(joint_bone(j)));
    sk.joints[j].parent = humanoid_parent(j);
    sk.joints[j].length_group = humanoid_length_group(j);
    sk.joints[j].rest_position = to_m(joints_dm[j]);
  }

  // ---- sites ----
  auto extreme_vertex = [&](auto&& accept, auto&& score) {
    int32_t best = -1;
    for (int32_t i = 0; i < mesh.vertex_count(); ++i)
      if (accept(i) && (best < 0 || score(i) > score(best))) best = i;
    return best;
  };
  const int32_t head_top =
      extreme_vertex([](int32_t) { return true; }, [&](int32_t i) { return mesh.positions[i].y; });
  sk.sites.push_back({"head_top", kSkullbase, to_m(mesh.positions[head_top])});
  for (int side = 0; side < 2; ++side) {
    const int wr = side ? kRWrist : kLWrist;
    const int an = side ? kRAnkle : kLAnkle;
    SCANRIG_ASSIGN_OR_RETURN(Vec3 finger, bone_tail(side ? "finger3-3.R" : "finger3-3.L"));
    const Vec3 hand_dir = normalized(finger - joints_dm[wr]);
    const int32_t hand =
        extreme_vertex([&](int32_t i) { return dominant_bone(mesh.skin[i]) == wr; },
                       [&](int32_t i) { return dot(mesh.positions[i] - joints_dm[wr], hand_dir); });
    const int32_t toe = extreme_vertex([&](int32_t i) { return dominant_bone(mesh.skin[i]) == an; },
                                       [&](int32_t i) { return mesh.positions[i].z; });
    if (hand < 0 || toe < 0)
      return absl::FailedPreconditionError("makehuman: no hand or foot vertices after weighting");
    sk.sites.push_back({side ? "r_hand_tip" : "l_hand_tip", wr, to_m(mesh.positions[hand])});
    sk.sites.push_back({side ? "r_toe_tip" : "l_toe_tip", an, to_m(mesh.positions[toe])});
  }
  auto site_pos = [&](const std::string& name) {
    for (const SiteSpec& s : sk.sites)
      if (s.name == name) return s.rest_position;
    return Vec3{};
  };

  // ---- segment axes, lengths, DOFs ----
  auto& J = sk.joints;
  set_segment_axes(&sk, {site_pos("head_top"), site_pos("l_hand_tip"), site_pos("r_hand_tip"),
                         site_pos("l_toe_tip"), site_pos("r_toe_tip")});
  auto len = [&](int a, Vec3 b) { return distance(J[a].rest_position, b); };
  auto pair_len = [&](int l, Vec3 lb, int r, Vec3 rb) { return 0.5 * (len(l, lb) + len(r, rb)); };
  auto set_group = [&](int g, double rest) {
    sk.length_groups[g] = LengthGroupSpec{rest, 0.7 * rest, 1.3 * rest};
  };
  set_group(kSpine, len(kRoot, J[kVl1].rest_position) + len(kVl1, J[kSkullbase].rest_position));
  set_group(kHead, len(kSkullbase, site_pos("head_top")));
  set_group(kClavicle, pair_len(kLSternoclavicular, J[kLShoulder].rest_position, kRSternoclavicular,
                                J[kRShoulder].rest_position));
  set_group(kUpperArm,
            pair_len(kLShoulder, J[kLElbow].rest_position, kRShoulder, J[kRElbow].rest_position));
  set_group(kForearm,
            pair_len(kLElbow, J[kLWrist].rest_position, kRElbow, J[kRWrist].rest_position));
  set_group(kHand, pair_len(kLWrist, site_pos("l_hand_tip"), kRWrist, site_pos("r_hand_tip")));
  set_group(kThigh, pair_len(kLHip, J[kLKnee].rest_position, kRHip, J[kRKnee].rest_position));
  set_group(kShank, pair_len(kLKnee, J[kLAnkle].rest_position, kRKnee, J[kRAnkle].rest_position));
  set_group(kFoot, pair_len(kLAnkle, site_pos("l_toe_tip"), kRAnkle, site_pos("r_toe_tip")));
  set_anatomical_dofs(&sk);
  sk.max_root_translation_m = 100.0;
  return sk;
}

// The facial landmarks, in decimetres on the MakeHuman meshes (see TEMPLATE_FORMAT.md): eye
// and mouth corners from the holes, the profile points from base.obj's mid-sagittal body.
// `max_y` is the top of the head, `h` the body's scale for the search windows.
StatusOr<std::vector<LandmarkDefinition>> facial_landmarks(const TriangleMesh& mesh,
                                                           const Obj& base, const FaceHoles& holes,
                                                           double max_y, double h) {
  const std::vector<Vec3>& bp = base.positions;
  const Hole& mouth = holes.mouth;
  const Hole& l_eye = holes.l_eye;
  const Hole& r_eye = holes.r_eye;
  std::vector<LandmarkDefinition> landmarks;
  auto vertex_landmark = [&](const std::string& name, int32_t v) {
    // A vertex as a surface point: the first face using it, with weight 1 on that corner.
    for (int32_t f = 0; f < mesh.face_count(); ++f)
      for (int k = 0; k < 3; ++k)
        if (mesh.faces[f][k] == v) {
          LandmarkDefinition d{name, LandmarkDefinition::Kind::kSurface, 0, f, Vec3{}};
          d.barycentric[k] = 1;
          landmarks.push_back(d);
          return;
        }
  };
  auto loop_extreme = [&](const Hole& hole, double sign) {
    int32_t best = hole.loop[0];
    for (int32_t v : hole.loop)
      if (sign * mesh.positions[v].x > sign * mesh.positions[best].x) best = v;
    return best;
  };
  vertex_landmark("fdp_3.5", l_eye.centre);
  vertex_landmark("fdp_3.6", r_eye.centre);
  vertex_landmark("fdp_3.7", loop_extreme(l_eye, +1));   // left eye, outer (left) corner
  vertex_landmark("fdp_3.11", loop_extreme(l_eye, -1));  // left eye, inner (right) corner
  vertex_landmark("fdp_3.8", loop_extreme(r_eye, +1));   // right eye, inner (left) corner
  vertex_landmark("fdp_3.12", loop_extreme(r_eye, -1));  // right eye, outer (right) corner
  vertex_landmark("fdp_8.3", loop_extreme(mouth, +1));   // left mouth corner
  vertex_landmark("fdp_8.4", loop_extreme(mouth, -1));   // right mouth corner

  // The mid-sagittal profile of base.obj's body (vertices within 5 mm of x = 0).
  std::set<int32_t> body;
  for (size_t f = 0; f < base.faces.size(); ++f)
    if (base.face_group[f] == "body") body.insert(base.faces[f].begin(), base.faces[f].end());
  if (body.empty()) return absl::InvalidArgumentError("makehuman: base.obj has no 'body' group");
  const double y_mouth = mesh.positions[mouth.centre].y;
  const double y_eye = 0.5 * (mesh.positions[l_eye.centre].y + mesh.positions[r_eye.centre].y);
  const double y_top = max_y;
  auto front_most = [&](double y0, double y1, double max_abs_x) -> StatusOr<Vec3> {
    bool found = false;
    Vec3 best;
    for (int32_t v : body) {
      const Vec3 p = bp[v];
      if (std::abs(p.x) > max_abs_x || p.y < y0 || p.y > y1) continue;
      if (!found || p.z > best.z) best = p, found = true;
    }
    if (!found)
      return absl::FailedPreconditionError(
          absl::StrCat("makehuman: no base.obj body vertex on the face profile at y in [", y0, ", ",
                       y1, "] dm"));
    return best;
  };
  const double mid = 0.05 * h;  // 5 mm either side of the mid-sagittal plane
  SCANRIG_ASSIGN_OR_RETURN(Vec3 nose, front_most(y_mouth + 0.15 * h, y_eye, mid));
  SCANRIG_ASSIGN_OR_RETURN(Vec3 upper_lip, front_most(y_mouth, y_mouth + 0.15 * h, mid));
  SCANRIG_ASSIGN_OR_RETURN(Vec3 lower_lip, front_most(y_mouth - 0.15 * h, y_mouth, mid));
  SCANRIG_ASSIGN_OR_RETURN(Vec3 chin_boss, front_most(y_mouth - 0.45 * h, y_mouth - 0.15 * h, mid));
  const double y_hair = y_eye + 0.6 * (y_top - y_eye);
  SCANRIG_ASSIGN_OR_RETURN(Vec3 hairline, front_most(y_hair - 0.1 * h, y_hair + 0.1 * h, mid));
  // Chin bottom: the lowest profile point still at the front of the chin (within 5 cm of the
  // chin boss), i.e. where the chin turns into the underside of the jaw.
  Vec3 chin_bottom = chin_boss;
  for (int32_t v : body) {
    const Vec3 p = bp[v];
    if (std::abs(p.x) > mid || p.y > chin_boss.y || p.y < y_mouth - 0.7 * h) continue;
    if (p.z < chin_boss.z - 0.5 * h) continue;
    if (p.y < chin_bottom.y) chin_bottom = p;
  }
  // Nostril borders: the widest points of the nose's front part, level with its lower half.
  Vec3 l_nostril = nose, r_nostril = nose;
  for (int32_t v : body) {
    const Vec3 p = bp[v];
    if (p.y < nose.y - 0.2 * h || p.y > nose.y + 0.05 * h || p.z < nose.z - 0.25 * h) continue;
    if (p.x > l_nostril.x) l_nostril = p;
    if (p.x < r_nostril.x) r_nostril = p;
  }
  landmarks.push_back(surface_landmark(mesh, "fdp_9.3", nose));
  landmarks.push_back(surface_landmark(mesh, "fdp_8.1", upper_lip));
  landmarks.push_back(surface_landmark(mesh, "fdp_8.2", lower_lip));
  landmarks.push_back(surface_landmark(mesh, "fdp_2.10", chin_boss));
  landmarks.push_back(surface_landmark(mesh, "fdp_2.1", chin_bottom));
  landmarks.push_back(surface_landmark(mesh, "fdp_11.1", hairline));
  landmarks.push_back(surface_landmark(mesh, "fdp_9.1", l_nostril));
  landmarks.push_back(surface_landmark(mesh, "fdp_9.2", r_nostril));
  return landmarks;
}

// Density: the proxy's 744 vertices are coarser than the paper's ~1000-vertex model
// Longest edges are split at their midpoints (the proxy's shape is kept; the fit moves the
// new vertices onto the subject) so that each level of detail samples the body about as
// densely as the mannequin's: level 3 of 744 vertices has a 7 mm vertex spacing, under the
// wavelength of fine skin and cloth detail. Surface landmarks are carried exactly.
void densify(int control_vertices, TriangleMesh* mesh_inout,
             std::vector<LandmarkDefinition>* landmarks_inout) {
  TriangleMesh& mesh = *mesh_inout;
  std::vector<LandmarkDefinition>& landmarks = *landmarks_inout;
  if (control_vertices > mesh.vertex_count()) {
    std::vector<SurfacePoint> marks;
    std::vector<size_t> on_surface;
    for (size_t i = 0; i < landmarks.size(); ++i) {
      if (landmarks[i].kind != LandmarkDefinition::Kind::kSurface) continue;
      marks.push_back({landmarks[i].face, landmarks[i].barycentric});
      on_surface.push_back(i);
    }
    const int64_t target_faces =
        mesh.face_count() + 2 * int64_t{control_vertices - mesh.vertex_count()};
    // Only edges within one body segment: a midpoint of an edge across a joint gets blended
    // weights and is crushed by linear blend skinning when the joint bends (0.5 degree
    // triangles at the wrists after registration).
    split_longest_edges(&mesh, target_faces, &marks, [&](int32_t a, int32_t b) {
      return dominant_bone(mesh.skin[a]) == dominant_bone(mesh.skin[b]);
    });
    for (size_t k = 0; k < on_surface.size(); ++k) {
      landmarks[on_surface[k]].face = marks[k].face;
      landmarks[on_surface[k]].barycentric = marks[k].bary;
    }
  }
}

}  // namespace

Status MakeHumanImportSettings::validate() const {
  if (proxy.empty() || proxy.find('/') != std::string::npos ||
      proxy.find("..") != std::string::npos)
    return absl::InvalidArgumentError("MakeHumanImportSettings.proxy must be a plain file stem");
  if (control_vertices < 0 || control_vertices > 20000)
    return absl::InvalidArgumentError(
        "MakeHumanImportSettings.control_vertices must be in [0, 20000]");
  if (max_file_bytes <= 0)
    return absl::InvalidArgumentError("MakeHumanImportSettings.max_file_bytes must be positive");
  return pelt.validate();
}

StatusOr<Template> import_makehuman(const std::string& directory,
                                    const MakeHumanImportSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  const fs::path dir(directory);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return absl::NotFoundError("makehuman: '" + directory + "' is not a directory");
  const int64_t cap = settings.max_file_bytes;

  // ---- base mesh, proxy and its binding; the weights through the binding ----
  SCANRIG_ASSIGN_OR_RETURN(ProxyBody body, read_proxy_body(dir, settings));
  SCANRIG_ASSIGN_OR_RETURN(std::vector<JointWeights> proxy_w, proxy_weights(dir, cap, body));
  TriangleMesh& mesh = body.mesh;

  // ---- close the holes (eyes, mouth) with a fan around each hole's centroid ----
  SCANRIG_ASSIGN_OR_RETURN(const FaceHoles holes, close_holes(settings.proxy, &mesh, &proxy_w));

  mesh.skin.resize(mesh.positions.size());
  for (size_t i = 0; i < mesh.positions.size(); ++i) mesh.skin[i] = top4(proxy_w[i]);

  // Frame: metres, feet on y = 0 (as the mannequin), x and z as MakeHuman's.
  double min_y = 1e300, max_y = -1e300;
  for (const Vec3& p : mesh.positions) min_y = std::min(min_y, p.y), max_y = std::max(max_y, p.y);
  const MetreFrame frame{Vec3{0, -min_y, 0}};
  auto to_m = [&](Vec3 p) { return frame.to_m(p); };
  const double h = (max_y - min_y) / kReferenceHeightDm;  // body scale for the face windows

  // ---- skeleton, sites, segment axes, lengths, DOFs ----
  Template tmpl;
  tmpl.name = "makehuman";
  SCANRIG_ASSIGN_OR_RETURN(tmpl.skeleton,
                           build_skeleton(dir, cap, body.base.positions, mesh, frame));
  const Skeleton& sk = tmpl.skeleton;

  // ---- facial landmarks; the density of the control mesh ----
  SCANRIG_ASSIGN_OR_RETURN(std::vector<LandmarkDefinition> landmarks,
                           facial_landmarks(mesh, body.base, holes, max_y, h));
  densify(settings.control_vertices, &mesh, &landmarks);

  // ---- to metres ----
  for (Vec3& p : mesh.positions) p = to_m(p);
  compute_vertex_normals(mesh);

  // Joints and extremities; any other vocabulary name would have no definition here and is
  // caught by validate_template.
  for (int j = 0; j < kJointCount; ++j)
    landmarks.push_back({std::string(joint_name(j)), LandmarkDefinition::Kind::kJoint, j});
  for (size_t s = 0; s < sk.sites.size(); ++s)
    landmarks.push_back({sk.sites[s].name, LandmarkDefinition::Kind::kSite, static_cast<int>(s)});
  // Keep only vocabulary names (the joint list always is); order as the vocabulary.
  std::vector<LandmarkDefinition> ordered;
  for (const LandmarkInfo& info : landmark_vocabulary())
    for (const LandmarkDefinition& d : landmarks)
      if (d.name == info.name) ordered.push_back(d);
  tmpl.landmarks = std::move(ordered);
  tmpl.mesh = std::move(mesh);
  tmpl.provenance = absl::StrCat(
      "scanrig makehuman importer: ", settings.proxy, ".obj + ", settings.proxy,
      ".proxy bound to base.obj, default.mhskel, default_weights.mhw (MakeHuman, CC0) from '",
      fs::absolute(dir, ec).lexically_normal().string(), "'");

  SCANRIG_ASSIGN_OR_RETURN(PeltReport pelt, apply_humanoid_pelt_uv(&tmpl, settings.pelt));
  spdlog::info(
      "makehuman template: {} vertices, {} faces; pelt UV {} ({} ARAP iterations, best {}, {} "
      "guarded, "
      "{}), stretch mean {:.3f} max {:.3f} {}",
      tmpl.mesh.vertex_count(), tmpl.mesh.face_count(), pelt.method, pelt.arap_iterations,
      pelt.best_iteration, pelt.guarded_steps, pelt.termination, pelt.stats.mean_stretch,
      pelt.stats.max_stretch, pelt.notes);
  if (const Status s = validate_template(tmpl); !s.ok())
    return annotate(s, "makehuman: the imported template is invalid");
  return tmpl;
}

}  // namespace scanrig
