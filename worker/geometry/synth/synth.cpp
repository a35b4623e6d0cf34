#include "synth/synth.h"

#include <spdlog/spdlog.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>
#include <queue>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"
#include "core/stopwatch.h"
#include "io/mesh_file.h"
#include "mesh/normals.h"
#include "mesh/subdivide.h"
#include "mesh/topology.h"
#include "mesh/validate.h"
#include "model/kinematics.h"
#include "synth/synth_internal.h"

namespace scanrig {
namespace {

using namespace synth_internal;  // NOLINT(google-build-using-namespace): the module's own helpers

// ---- Pose ------------------------------------------------------------------------------------
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Pose random_pose(const Skeleton& sk, const SynthSettings& st) {
  Rng rng(st.seed, kPoseStream);
  Pose pose = Pose::rest(sk);
  const double f = st.pose_fraction;
  for (int j = 0; j < kJointCount; ++j) {
    const int off = sk.dof_offset(j);
    for (size_t k = 0; k < sk.joints[j].dofs.size(); ++k) {
      const DofSpec& d = sk.joints[j].dofs[k];
      double lo = f * d.lower_rad, hi = f * d.upper_rad;
      if (j == kRoot) {
        // Standing: the root only turns about the vertical.
        const double yaw = st.max_root_yaw_deg * kPi / 180;
        if (std::abs(d.axis.y) > 0.9) {
          lo = std::max(d.lower_rad, -yaw);
          hi = std::min(d.upper_rad, yaw);
        } else {
          lo = hi = 0;
        }
      } else if (ends_with(d.name, "hip.abduction")) {
        lo = 0;  // adducted legs would cross
      }
      pose.dofs[off + k] = rng.uniform(lo, hi);
    }
  }
  const double t = st.max_root_translation_m;
  pose.root_translation = {rng.uniform(-t, t), 0.0, rng.uniform(-t, t)};
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& l = sk.length_groups[g];
    const double v = rng.uniform(-st.length_variation, st.length_variation);
    pose.lengths_m[g] = std::clamp(l.rest_length_m * (1 + v), l.lower_m, l.upper_m);
  }
  return pose;
}

// ---- Body shape ------------------------------------------------------------------------------
struct Wave {
  Vec3 k;  // 2 pi / wavelength * direction
  double phase = 0;
  double amplitude = 0;
  double at(Vec3 x) const { return amplitude * std::sin(dot(k, x) + phase); }
};

std::vector<Wave> random_waves(Rng& rng, int n, double min_wavelength, double max_wavelength,
                               double amplitude) {
  std::vector<Wave> w(n);
  for (Wave& v : w) {
    const double lambda = rng.uniform(min_wavelength, max_wavelength);
    v.k = (2 * kPi / lambda) * rng.unit_vector();
    v.phase = rng.uniform(0, 2 * kPi);
    v.amplitude = amplitude;
  }
  return w;
}

// Hands, feet and the head take a quarter of the variation: +-12 mm on a 3 cm hand is not a
// body shape.
double bone_shape_factor(int bone) {
  switch (bone) {
    case kLWrist:
    case kRWrist:
    case kLAnkle:
    case kRAnkle:
    case kSkullbase:
      return 0.25;
    default:
      return 1.0;
  }
}

// A smooth displacement along the rest normals: per-bone girth offsets (the same on both
// sides) blended by the skin weights, plus low-frequency waves.
void apply_body_shape(TriangleMesh* m, const SynthSettings& st) {
  Rng rng(st.seed, kShapeStream);
  const double a = st.shape_amplitude_mm * 1e-3;
  std::array<double, kJointCount> girth{};
  for (int j = 0; j < kJointCount; ++j) {
    const std::string name(joint_name(j));
    if (name.rfind("r_", 0) == 0) {
      girth[j] = girth[joint_by_name("l_" + name.substr(2))];
    } else {
      girth[j] = bone_shape_factor(j) * rng.uniform(-a, a);
    }
  }
  const std::vector<Wave> waves = random_waves(rng, 4, 0.4, 1.2, 0.25 * a);
  const std::vector<Vec3> normals = area_weighted_vertex_normals(*m);
  for (int i = 0; i < m->vertex_count(); ++i) {
    double g = 0, factor = 0;
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const double w = m->skin[i].weight[k];
      g += w * girth[m->skin[i].bone[k]];
      factor += w * bone_shape_factor(m->skin[i].bone[k]);
    }
    double d = g;
    for (const Wave& w : waves) d += factor * w.at(m->positions[i]);
    m->positions[i] += d * normals[i];
  }
}

// ---- Densification with exact landmark tracking ----------------------------------------------
// One level of Loop subdivision: subdivide_once for topology and attributes, then Loop's
// stencils for the positions (Warren's weights for the even vertices).
TriangleMesh loop_subdivide(const TriangleMesh& parent, std::vector<SurfacePoint>* marks) {
  SubdivisionStep step;
  TriangleMesh child = subdivide_once(parent, &step);
  const EdgeTopology topo = build_edge_topology(parent);
  const int32_t nv = parent.vertex_count();
  std::vector<Vec3> ring(nv);
  std::vector<int> valence(nv, 0);
  for (const Edge& e : topo.edges) {
    ring[e[0]] += parent.positions[e[1]];
    ring[e[1]] += parent.positions[e[0]];
    ++valence[e[0]];
    ++valence[e[1]];
  }
  for (int32_t v = 0; v < nv; ++v) {
    const int n = valence[v];
    if (n < 3) continue;
    const double beta = n == 3 ? 3.0 / 16 : 3.0 / (8.0 * n);
    child.positions[v] = (1 - n * beta) * parent.positions[v] + beta * ring[v];
  }
  for (int32_t e = 0; e < topo.edge_count(); ++e) {
    const Vec3 a = parent.positions[topo.edges[e][0]], b = parent.positions[topo.edges[e][1]];
    if (topo.incident_face_count(e) != 2) continue;  // a boundary edge keeps its midpoint
    Vec3 opp{};
    for (int s = 0; s < 2; ++s) {
      const int32_t h = topo.edge_halfedges[topo.edge_offsets[e] + s];
      opp += parent.positions[parent.faces[h / 3][(h % 3 + 2) % 3]];
    }
    child.positions[nv + e] = 0.375 * (a + b) + 0.125 * opp;
  }
  // Children of face f are 4f .. 4f+3: (a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca).
  for (SurfacePoint& sp : *marks) {
    const double b0 = sp.bary.x, b1 = sp.bary.y, b2 = sp.bary.z;
    const int f = sp.face;
    if (b0 >= 0.5) {
      sp = {4 * f, Vec3{2 * b0 - 1, 2 * b1, 2 * b2}};
    } else if (b1 >= 0.5) {
      sp = {4 * f + 1, Vec3{2 * b1 - 1, 2 * b2, 2 * b0}};
    } else if (b2 >= 0.5) {
      sp = {4 * f + 2, Vec3{2 * b2 - 1, 2 * b0, 2 * b1}};
    } else {
      sp = {4 * f + 3, Vec3{1 - 2 * b2, 1 - 2 * b0, 1 - 2 * b1}};
    }
  }
  return child;
}

Vec3 surface_point(const TriangleMesh& m, const SurfacePoint& sp) {
  const Face& f = m.faces[sp.face];
  return sp.bary.x * m.positions[f[0]] + sp.bary.y * m.positions[f[1]] +
         sp.bary.z * m.positions[f[2]];
}

// ---- Detail ----------------------------------------------------------------------------------
// Folds: band-limited waves (2.5-8 cm) under a low-frequency envelope, so some regions fold and
// others are smooth; texture: shorter waves (8-20 mm) at 15 % of the amplitude.
class Detail {
 public:
  Detail(const SynthSettings& st) {
    Rng rng(st.seed, kDetailStream);
    const double a = st.detail_amplitude_mm * 1e-3;
    folds_ = random_waves(rng, 8, 0.025, 0.08, a / 4);
    envelope_ = random_waves(rng, 2, 0.5, 1.0, 0.5);
    texture_ = random_waves(rng, 6, 0.008, 0.02, 0.15 * a / 3);
  }
  double at(Vec3 x) const {
    double e = 0.5;
    for (const Wave& w : envelope_) e += 0.5 * w.at(x);
    e = std::clamp(e, 0.0, 1.0);
    double fold = 0, tex = 0;
    for (const Wave& w : folds_) fold += w.at(x);
    for (const Wave& w : texture_) tex += w.at(x);
    return e * fold + tex;
  }

 private:
  std::vector<Wave> folds_, envelope_, texture_;
};

// ---- Scanner degradation ---------------------------------------------------------------------
enum class HoleRegion { kSoles, kHeadTop, kArmpits, kAnywhere };

// Where a scanner misses the surface: soles (on the platform), the top of the head (above the
// cameras), under the arms (occluded).
bool in_region(HoleRegion r, const SkinInfluences& s, Vec3 n) {
  switch (r) {
    case HoleRegion::kSoles: {
      const int b = dominant_bone(s);
      return (b == kLAnkle || b == kRAnkle) && n.y < -0.6;
    }
    case HoleRegion::kHeadTop:
      return dominant_bone(s) == kSkullbase && n.y > 0.75;
    case HoleRegion::kArmpits: {
      const double w = std::max(bone_weight(s, kLShoulder), bone_weight(s, kRShoulder));
      return w > 0.1 && w < 0.9 && n.y < -0.2;
    }
    case HoleRegion::kAnywhere:
      return true;
  }
  return true;
}

// Removes patches of faces (grown from random seeds by centroid distance) until `fraction` of
// the area is gone. Returns the face mask (1 = removed) and the removed area fraction.
std::vector<char> choose_holes(const TriangleMesh& m, double fraction, Rng& rng,
                               double* removed_fraction) {
  const int32_t nf = m.face_count();
  std::vector<char> removed(nf, 0);
  *removed_fraction = 0;
  if (fraction <= 0) return removed;
  const EdgeTopology topo = build_edge_topology(m);
  std::vector<double> area(nf);
  std::vector<Vec3> centroid(nf);
  double total = 0;
  for (int32_t f = 0; f < nf; ++f) {
    const Vec3 a = m.positions[m.faces[f][0]], b = m.positions[m.faces[f][1]],
               c = m.positions[m.faces[f][2]];
    area[f] = 0.5 * norm(cross(b - a, c - a));
    centroid[f] = (a + b + c) / 3.0;
    total += area[f];
  }
  const std::vector<Vec3> fn = compute_face_normals(m);
  const auto neighbours = [&](int32_t f, auto&& visit) {
    for (int k = 0; k < 3; ++k) {
      const int32_t e = topo.face_edges[f][k];
      for (int32_t i = topo.edge_offsets[e]; i < topo.edge_offsets[e + 1]; ++i) {
        const int32_t g = topo.edge_halfedges[i] / 3;
        if (g != f) visit(g);
      }
    }
  };
  const std::pair<HoleRegion, double> shares[] = {{HoleRegion::kSoles, 0.35},
                                                  {HoleRegion::kHeadTop, 0.15},
                                                  {HoleRegion::kArmpits, 0.30},
                                                  {HoleRegion::kAnywhere, 0.20}};
  double removed_area = 0, carry = 0;
  std::vector<char> visited(nf, 0);
  for (const auto& [region, share] : shares) {
    double budget = share * fraction * total + carry;
    std::vector<int32_t> candidates;
    for (int32_t f = 0; f < nf; ++f) {
      if (in_region(region, m.skin[m.faces[f][0]], fn[f])) candidates.push_back(f);
    }
    const double patch = region == HoleRegion::kAnywhere ? budget / 3 : budget / 2;
    for (int attempt = 0; attempt < 16 && budget > 0 && !candidates.empty(); ++attempt) {
      const int32_t seed = candidates[rng.index(candidates.size())];
      if (removed[seed]) continue;
      // Nearest-first growth within the region.
      using Item = std::pair<double, int32_t>;
      std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
      std::vector<int32_t> touched;
      queue.push({0.0, seed});
      visited[seed] = 1;
      touched.push_back(seed);
      double grown = 0;
      const double goal = std::min(patch, budget);
      while (!queue.empty() && grown < goal) {
        const int32_t f = queue.top().second;
        queue.pop();
        removed[f] = 1;
        grown += area[f];
        neighbours(f, [&](int32_t g) {
          if (visited[g] || removed[g] || !in_region(region, m.skin[m.faces[g][0]], fn[g])) {
            return;
          }
          visited[g] = 1;
          touched.push_back(g);
          queue.push({distance(centroid[g], centroid[seed]), g});
        });
      }
      for (const int32_t f : touched) visited[f] = 0;
      budget -= grown;
      removed_area += grown;
    }
    carry = std::max(0.0, budget);  // a region too small passes its share on
  }
  *removed_fraction = removed_area / total;
  return removed;
}

// Keeps the faces not removed and the vertices they use, with their scalars (and, if asked,
// their skin weights).
template <class Mask>
TriangleMesh remove_faces(const TriangleMesh& m, const std::vector<Mask>& removed,
                          bool keep_skin = false) {
  TriangleMesh out;
  std::vector<int32_t> remap(m.vertex_count(), -1);
  std::vector<int32_t> kept;
  for (int32_t f = 0; f < m.face_count(); ++f) {
    if (removed[f]) continue;
    Face g;
    for (int c = 0; c < 3; ++c) {
      const int32_t v = m.faces[f][c];
      if (remap[v] < 0) {
        remap[v] = out.vertex_count();
        out.positions.push_back(m.positions[v]);
        kept.push_back(v);
      }
      g[c] = remap[v];
    }
    out.faces.push_back(g);
  }
  for (const auto& [name, values] : m.scalars) {
    std::vector<double>& to = out.scalars[name];
    for (const int32_t v : kept) to.push_back(values[v]);
  }
  if (keep_skin && m.has_skin()) {
    for (const int32_t v : kept) out.skin.push_back(m.skin[v]);
  }
  return out;
}

// Appends `part` (positions, faces, skin) to `mesh` with every new vertex labelled `region`.
void append_region(TriangleMesh* mesh, const TriangleMesh& part, SurfaceRegion region) {
  const int32_t base = mesh->vertex_count();
  mesh->positions.insert(mesh->positions.end(), part.positions.begin(), part.positions.end());
  mesh->skin.insert(mesh->skin.end(), part.skin.begin(), part.skin.end());
  mesh->skin.resize(mesh->positions.size());
  for (const Face& f : part.faces) mesh->faces.push_back({base + f[0], base + f[1], base + f[2]});
  mesh->scalars[std::string(kRegionScalar)].resize(mesh->positions.size(),
                                                   static_cast<double>(region));
}

// The dressed clean surface: the body without what the garment hides or the prop contains,
// then the garment, then the prop, labelled by region.
TriangleMesh dress(const TriangleMesh& body, const Dressing& dressing, SynthReport* report) {
  TriangleMesh out = remove_faces(body, dressing.hidden_body_faces, /*keep_skin=*/true);
  out.scalars[std::string(kRegionScalar)].assign(out.positions.size(),
                                                 static_cast<double>(SurfaceRegion::kBody));
  append_region(&out, dressing.garment, SurfaceRegion::kGarment);
  append_region(&out, dressing.prop, SurfaceRegion::kProp);
  for (const uint8_t h : dressing.hidden_body_faces) report->hidden_body_triangles += h;
  const std::vector<double>& label = out.scalars[std::string(kRegionScalar)];
  for (const Face& f : out.faces) {
    const int32_t r = static_cast<int32_t>(std::max({label[f[0]], label[f[1]], label[f[2]]}));
    ++report->region_triangles[r];
    report->region_area_m2[r] += 0.5 * norm(cross(out.positions[f[1]] - out.positions[f[0]],
                                                  out.positions[f[2]] - out.positions[f[0]]));
  }
  return out;
}

void add_outliers(TriangleMesh* scan, const TriangleMesh& clean, double fraction, Rng& rng,
                  int64_t* count) {
  const int64_t n = static_cast<int64_t>(fraction * scan->vertex_count() / 3.0);
  *count = n;
  for (int64_t i = 0; i < n; ++i) {
    const int32_t v = static_cast<int32_t>(rng.index(clean.positions.size()));
    const Vec3 c = clean.positions[v] + rng.uniform(0.02, 0.15) * clean.normals[v] +
                   rng.uniform(0.0, 0.05) * rng.unit_vector();
    const int32_t base = scan->vertex_count();
    for (int k = 0; k < 3; ++k) scan->positions.push_back(c + 0.003 * rng.unit_vector());
    scan->faces.push_back({base, base + 1, base + 2});
  }
  // Labelled scans: an outlier is stray surface, counted with the body.
  for (auto& [name, values] : scan->scalars) values.resize(scan->positions.size(), 0.0);
}

}  // namespace

Status SynthSettings::validate() const {
  const auto bad = [](auto... parts) { return absl::InvalidArgumentError(absl::StrCat(parts...)); };
  if (target_triangles < 10'000 || target_triangles > 1'000'000) {
    return bad("target_triangles = ", target_triangles, " is outside 10^4 .. 10^6");
  }
  if (!(pose_fraction >= 0 && pose_fraction <= 1)) {
    return bad("pose_fraction = ", pose_fraction, " is outside [0, 1]");
  }
  if (!(max_root_yaw_deg >= 0 && max_root_yaw_deg <= 180)) {
    return bad("max_root_yaw_deg = ", max_root_yaw_deg, " is outside [0, 180]");
  }
  if (!(max_root_translation_m >= 0 && max_root_translation_m <= 10)) {
    return bad("max_root_translation_m = ", max_root_translation_m, " is outside [0, 10]");
  }
  if (!(length_variation >= 0 && length_variation <= 0.3)) {
    return bad("length_variation = ", length_variation, " is outside [0, 0.3]");
  }
  const std::pair<const char*, double> mm[] = {{"shape_amplitude_mm", shape_amplitude_mm},
                                               {"detail_amplitude_mm", detail_amplitude_mm},
                                               {"noise_mm", noise_mm},
                                               {"landmark_noise_mm", landmark_noise_mm}};
  for (const auto& [name, v] : mm) {
    if (!(v >= 0 && v <= 50)) return bad(name, " = ", v, " is outside [0, 50] mm");
  }
  if (!(hole_fraction >= 0 && hole_fraction <= 0.5)) {
    return bad("hole_fraction = ", hole_fraction, " is outside [0, 0.5]");
  }
  if (!(outlier_fraction >= 0 && outlier_fraction <= 0.5)) {
    return bad("outlier_fraction = ", outlier_fraction, " is outside [0, 0.5]");
  }
  return absl::OkStatus();
}

StatusOr<Subject> make_subject(const Template& tmpl, const SynthSettings& settings) {
  const Stopwatch watch;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(validate_mesh(tmpl.mesh));
  SCANRIG_RETURN_IF_ERROR(validate_skeleton(tmpl.skeleton));
  if (tmpl.mesh.skin.size() != tmpl.mesh.positions.size()) {
    return absl::InvalidArgumentError(absl::StrCat("template ", tmpl.name, " has no skin weights (",
                                                   tmpl.mesh.skin.size(), " for ",
                                                   tmpl.mesh.vertex_count(), " vertices)"));
  }
  Subject subject;
  subject.template_name = tmpl.name;
  subject.settings = settings;
  const Skeleton& sk = tmpl.skeleton;
  subject.pose = random_pose(sk, settings);
  SCANRIG_RETURN_IF_ERROR(check_pose_in_bounds(sk, subject.pose));

  // Surface landmarks as (face, barycentric) on the control mesh, carried through every step.
  std::vector<SurfacePoint> marks;
  std::vector<std::string> mark_names;
  for (const LandmarkDefinition& d : tmpl.landmarks) {
    if (d.kind != LandmarkDefinition::Kind::kSurface) continue;
    if (d.face < 0 || d.face >= tmpl.mesh.face_count()) {
      return absl::InvalidArgumentError(
          absl::StrCat("landmark ", d.name, " has face ", d.face, " outside the template mesh"));
    }
    marks.push_back({d.face, d.barycentric});
    mark_names.push_back(d.name);
  }

  // Rest-pose body: shape, then densify.
  TriangleMesh rest = tmpl.mesh;
  apply_body_shape(&rest, settings);
  int levels = 0;
  while (rest.face_count() * (int64_t{4} << (2 * levels)) <= settings.target_triangles) ++levels;
  int64_t control_faces = settings.target_triangles >> (2 * levels);
  control_faces += control_faces % 2;  // a closed triangle mesh has an even face count
  control_faces = std::max<int64_t>(control_faces, rest.face_count());
  subject.report.control_edge_splits = split_longest_edges(&rest, control_faces, &marks);
  for (int l = 0; l < levels; ++l) rest = loop_subdivide(rest, &marks);
  subject.report.subdivision_levels = levels;

  // Pose, then detail along the posed normals as a function of the rest position.
  TriangleMesh clean;
  clean.faces = rest.faces;
  clean.skin = rest.skin;
  clean.positions = skin_positions(sk, rest, subject.pose);
  const std::vector<Vec3> posed_normals = area_weighted_vertex_normals(clean);
  const Detail detail(settings);
  for (int i = 0; i < clean.vertex_count(); ++i) {
    clean.positions[i] += detail.at(rest.positions[i]) * posed_normals[i];
  }
  compute_vertex_normals(clean);
  subject.report.clean_triangles = clean.face_count();

  // Landmarks from the definitions through the posed model.
  const SkeletonState state = forward_kinematics(sk, subject.pose);
  size_t next_mark = 0;
  for (const LandmarkDefinition& d : tmpl.landmarks) {
    Vec3 p;
    switch (d.kind) {
      case LandmarkDefinition::Kind::kJoint:
        p = state.joint_world[d.index].translation;
        break;
      case LandmarkDefinition::Kind::kSite: {
        const SiteSpec& s = sk.sites[d.index];
        p = bone_point(sk, state, s.joint, s.rest_position);
        break;
      }
      case LandmarkDefinition::Kind::kSurface:
        p = surface_point(clean, marks[next_mark++]);
        break;
    }
    subject.landmarks.points[d.name] = p;
  }
  if (settings.landmark_noise_mm > 0) {
    Rng rng(settings.seed, kLandmarkStream);
    const double s = settings.landmark_noise_mm * 1e-3;
    for (const auto& [name, p] : subject.landmarks.points) {
      const Vec3 e{rng.normal(), rng.normal(), rng.normal()};
      subject.noisy_landmarks.points[name] = p + s * e;
    }
  }

  // Garment and prop over the posed body, replacing the body where they hide it.
  if (settings.garment != GarmentKind::kNone || settings.prop != PropKind::kNone) {
    const Dressing dressing =
        dress_body(sk, subject.pose, clean, settings.garment, settings.prop, settings.seed);
    clean = dress(clean, dressing, &subject.report);
    compute_vertex_normals(clean);
    subject.report.clean_triangles = clean.face_count();
  }

  // The scan: noise, holes, outliers.
  TriangleMesh scan = clean;
  if (settings.noise_mm > 0) {
    Rng rng(settings.seed, kNoiseStream);
    for (int i = 0; i < scan.vertex_count(); ++i) {
      scan.positions[i] += (settings.noise_mm * 1e-3 * rng.normal()) * clean.normals[i];
    }
  }
  if (settings.hole_fraction > 0) {
    Rng rng(settings.seed, kHoleStream);
    const std::vector<char> removed =
        choose_holes(clean, settings.hole_fraction, rng, &subject.report.hole_area_fraction);
    scan = remove_faces(scan, removed);
  } else {
    scan.skin.clear();
    scan.normals.clear();
  }
  if (settings.outlier_fraction > 0) {
    Rng rng(settings.seed, kOutlierStream);
    add_outliers(&scan, clean, settings.outlier_fraction, rng, &subject.report.outlier_triangles);
  }
  compute_vertex_normals(scan);
  subject.report.scan_triangles = scan.face_count();
  subject.report.scan_vertices = scan.vertex_count();
  subject.clean = std::move(clean);
  subject.scan = std::move(scan);
  subject.report.seconds = watch.seconds();
  spdlog::debug(
      "synth: {} clean triangles ({} levels, {} control splits), scan {} triangles, "
      "{:.1f} % holes, {} outliers, {:.2f} s",
      subject.report.clean_triangles, levels, subject.report.control_edge_splits,
      subject.report.scan_triangles, 100 * subject.report.hole_area_fraction,
      subject.report.outlier_triangles, subject.report.seconds);
  return subject;
}

std::string truth_to_json(const Subject& s, const Skeleton& sk) {
  nlohmann::ordered_json j;
  j["template"] = s.template_name;
  const SynthSettings& st = s.settings;
  j["settings"] = {{"seed", st.seed},
                   {"target_triangles", st.target_triangles},
                   {"pose_fraction", st.pose_fraction},
                   {"max_root_yaw_deg", st.max_root_yaw_deg},
                   {"max_root_translation_m", st.max_root_translation_m},
                   {"length_variation", st.length_variation},
                   {"shape_amplitude_mm", st.shape_amplitude_mm},
                   {"detail_amplitude_mm", st.detail_amplitude_mm},
                   {"noise_mm", st.noise_mm},
                   {"hole_fraction", st.hole_fraction},
                   {"outlier_fraction", st.outlier_fraction},
                   {"landmark_noise_mm", st.landmark_noise_mm}};
  j["units"] = "m";
  j["root_translation_m"] = {s.pose.root_translation.x, s.pose.root_translation.y,
                             s.pose.root_translation.z};
  nlohmann::ordered_json dofs = nlohmann::ordered_json::object();
  for (int jt = 0; jt < kJointCount; ++jt) {
    const int off = sk.dof_offset(jt);
    for (size_t k = 0; k < sk.joints[jt].dofs.size(); ++k) {
      dofs[sk.joints[jt].dofs[k].name] = s.pose.dofs[off + k];
    }
  }
  j["dofs_rad"] = dofs;
  nlohmann::ordered_json lengths = nlohmann::ordered_json::object();
  for (int g = 0; g < kLengthGroupCount; ++g) {
    lengths[std::string(length_group_name(g))] = s.pose.lengths_m[g];
  }
  j["lengths_m"] = lengths;
  j["parameters"] = s.pose.to_vector();  // Pose::to_vector order
  j["counts"] = {{"clean_triangles", s.report.clean_triangles},
                 {"scan_triangles", s.report.scan_triangles},
                 {"scan_vertices", s.report.scan_vertices},
                 {"outlier_triangles", s.report.outlier_triangles},
                 {"hole_area_fraction", s.report.hole_area_fraction},
                 {"subdivision_levels", s.report.subdivision_levels}};
  if (st.garment != GarmentKind::kNone || st.prop != PropKind::kNone) {
    // Which part of truth_clean.ply and scan.ply is what: their vertex property "region".
    nlohmann::ordered_json regions = nlohmann::ordered_json::object();
    for (int32_t r = 0; r < kSurfaceRegionCount; ++r) {
      regions[std::string(region_name(r))] = {{"label", r},
                                              {"clean_triangles", s.report.region_triangles[r]},
                                              {"clean_area_m2", s.report.region_area_m2[r]}};
    }
    j["dressing"] = {{"garment", garment_name(st.garment)},
                     {"prop", prop_name(st.prop)},
                     {"vertex_property", kRegionScalar},
                     {"hidden_body_triangles", s.report.hidden_body_triangles},
                     {"regions", regions}};
  }
  return j.dump(2) + "\n";
}

Status write_subject(const Subject& s, const Skeleton& sk, const std::string& directory) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot create output directory ", directory, ": ", ec.message()));
  }
  const fs::path dir(directory);
  SCANRIG_RETURN_IF_ERROR(write_mesh(dir / "scan.drc", s.scan));
  SCANRIG_RETURN_IF_ERROR(write_mesh(dir / "scan.ply", s.scan));
  SCANRIG_RETURN_IF_ERROR(write_mesh(dir / "truth_clean.ply", s.clean));
  SCANRIG_RETURN_IF_ERROR(write_landmarks_file((dir / "landmarks.json").string(), s.landmarks));
  if (!s.noisy_landmarks.points.empty()) {
    SCANRIG_RETURN_IF_ERROR(
        write_landmarks_file((dir / "landmarks_noisy.json").string(), s.noisy_landmarks));
  }
  const std::string truth = truth_to_json(s, sk);
  return write_file((dir / "truth.json").string(), truth);
}

}  // namespace scanrig
