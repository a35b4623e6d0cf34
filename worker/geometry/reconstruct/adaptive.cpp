// Adaptive reconstruction by newest-vertex bisection with conforming closure.
#include <algorithm>
#include <cmath>
#include <queue>
#include <string>
#include <unordered_map>

#include "core/stopwatch.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

uint64_t refinement_edge_key(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

// A triangle (v0, v1, v2), counter-clockwise, whose refinement edge is (v0, v1) and whose
// newest vertex is v2; `ab` holds each corner's (a, b) in the control face it lies in, and
// nbr[k] the triangle across edge (v[k], v[k+1]) (-1: none). The neighbours are kept on the
// triangles, not in an edge table: a bisection touches only the triangles it replaces and
// their neighbours, where a hash table of edges cost a third of the refinement's time.
struct Tri {
  int32_t v[3];
  Vec2 ab[3];
  int32_t nbr[3];
  int32_t face;
  int depth;
  bool alive;
  double error;  // error() when the triangle was made: queued once, reported at the end
};

class Refiner {
 public:
  Refiner(const TriangleMesh& control, const std::vector<Vec3>& normals,
          const DisplacementImage& image, const AdaptiveSettings& settings)
      : control_(control), normals_(normals), image_(image), settings_(settings) {}

  Status run(ReconstructedMesh& out, AdaptiveReport& report) {
    SCANRIG_RETURN_IF_ERROR(init());
    using Entry = std::pair<double, int32_t>;
    std::vector<Entry> storage;
    storage.reserve(tris_.capacity());
    std::priority_queue<Entry> queue(std::less<Entry>(), std::move(storage));
    for (int32_t t = 0; t < static_cast<int32_t>(tris_.size()); ++t) queue.push({measure(t), t});
    report.termination = "target_error";
    while (!queue.empty()) {
      const auto [e, t] = queue.top();
      queue.pop();
      if (!tris_[t].alive) continue;
      if (e <= settings_.target_error_m) break;
      if (alive_ >= settings_.max_triangles) {
        report.termination = "max_triangles";
        break;
      }
      if (tris_[t].depth >= settings_.max_depth) {
        report.termination = "max_depth";
        continue;  // leave it; others may still need work
      }
      const size_t before = tris_.size();
      SCANRIG_RETURN_IF_ERROR(refine(t, 0));
      for (size_t c = before; c < tris_.size(); ++c) {
        const int32_t child = static_cast<int32_t>(c);
        if (tris_[c].alive) queue.push({measure(child), child});
      }
    }
    emit(out, report);
    return absl::OkStatus();
  }

 private:
  struct Placed {
    Vec3 p;
    double d;
  };
  Placed place(int32_t face, Vec2 ab) const {
    Vec3 pc, nc;
    control_point_and_normal(control_, normals_, face, ab.x, ab.y, &pc, &nc);
    const double d = sample_bilinear(image_, chart_point(control_, face, ab.x, ab.y));
    return {pc + d * nc, d};
  }

  int32_t add_vertex(Vec3 p, NormalVolumeCoordinates c) {
    positions_.push_back(p);
    binding_.push_back(c);
    return static_cast<int32_t>(positions_.size() - 1);
  }

  // Stores and returns triangle t's error.
  double measure(int32_t t) { return tris_[t].error = error(t); }

  // In triangle x, the neighbour across edge {a, b} becomes `now`.
  void repoint(int32_t x, int32_t a, int32_t b, int32_t now) {
    if (x < 0) return;
    Tri& X = tris_[x];
    for (int k = 0; k < 3; ++k) {
      if (refinement_edge_key(X.v[k], X.v[(k + 1) % 3]) == refinement_edge_key(a, b)) {
        X.nbr[k] = now;
        return;
      }
    }
  }
  void join(int32_t x, int kx, int32_t y, int ky) {
    tris_[x].nbr[kx] = y;
    tris_[y].nbr[ky] = x;
  }

  Status init() {
    const int32_t nv = control_.vertex_count();
    // A bisection replaces one triangle by two and each takes a queue entry: the triangle
    // budget bounds them (closure may add a few more; the vectors grow then).
    const size_t expected = static_cast<size_t>(control_.face_count()) +
                            2 * static_cast<size_t>(std::max<int64_t>(settings_.max_triangles, 0));
    tris_.reserve(expected);
    positions_.reserve(expected / 4 + nv);
    binding_.reserve(expected / 4 + nv);
    std::vector<double> d_sum(nv, 0.0);
    std::vector<int> d_n(nv, 0);
    std::vector<NormalVolumeCoordinates> where(nv);
    const Vec2 corner_ab[3] = {{1, 0}, {0, 1}, {0, 0}};
    for (int32_t f = 0; f < control_.face_count(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int32_t v = control_.faces[f][k];
        d_sum[v] += place(f, corner_ab[k]).d;  // seams: the mean over the chart copies
        if (d_n[v]++ == 0) where[v] = {f, corner_ab[k].x, corner_ab[k].y, 0};
      }
    }
    for (int32_t v = 0; v < nv; ++v) {
      where[v].d = d_n[v] ? d_sum[v] / d_n[v] : 0;
      add_vertex(d_n[v] ? normal_volume_point(control_, normals_, where[v]) : control_.positions[v],
                 where[v]);
    }
    for (int32_t f = 0; f < control_.face_count(); ++f) {
      // Longest edge first (ties by vertex ids, so both sides of an edge agree).
      int best = 0;
      double best_len = -1;
      uint64_t best_key = 0;
      for (int k = 0; k < 3; ++k) {
        const int32_t a = control_.faces[f][k], b = control_.faces[f][(k + 1) % 3];
        const double len = squared_norm(control_.positions[a] - control_.positions[b]);
        const uint64_t key = refinement_edge_key(a, b);
        if (len > best_len || (len == best_len && key > best_key)) {
          best = k, best_len = len, best_key = key;
        }
      }
      Tri t;
      for (int k = 0; k < 3; ++k) {
        t.v[k] = control_.faces[f][(best + k) % 3];
        t.ab[k] = corner_ab[(best + k) % 3];
      }
      t.nbr[0] = t.nbr[1] = t.nbr[2] = -1;
      t.face = f;
      t.depth = 0;
      t.alive = true;
      t.error = 0;
      tris_.push_back(t);
    }
    // The control mesh's edge adjacency, by vertex pairs.
    std::unordered_map<uint64_t, std::pair<int32_t, int>> open;  // edge -> (triangle, k) so far
    open.reserve(2 * tris_.size());
    for (int32_t t = 0; t < static_cast<int32_t>(tris_.size()); ++t) {
      for (int k = 0; k < 3; ++k) {
        const uint64_t key = refinement_edge_key(tris_[t].v[k], tris_[t].v[(k + 1) % 3]);
        const auto [it, first] = open.try_emplace(key, t, k);
        if (first) continue;
        const auto [other, other_k] = it->second;
        if (other < 0 || tris_[other].nbr[other_k] >= 0) {
          return absl::InvalidArgumentError(
              "reconstruct_adaptive: the control mesh has an edge shared by more than two "
              "triangles (face " +
              std::to_string(tris_[t].face) + ")");
        }
        join(t, k, other, other_k);
      }
    }
    alive_ = control_.face_count();
    return absl::OkStatus();
  }

  // Deviation of the displaced surface from the flat triangle at the edge midpoints and the
  // centroid: what one more bisection could at most recover there.
  double error(int32_t ti) const {
    const Tri& t = tris_[ti];
    const Vec3 x[3] = {positions_[t.v[0]], positions_[t.v[1]], positions_[t.v[2]]};
    double e = 0;
    const double w[4][3] = {{0.5, 0.5, 0}, {0, 0.5, 0.5}, {0.5, 0, 0.5}, {1. / 3, 1. / 3, 1. / 3}};
    for (const auto& c : w) {
      const Vec2 ab = c[0] * t.ab[0] + c[1] * t.ab[1] + c[2] * t.ab[2];
      const Vec3 flat = c[0] * x[0] + c[1] * x[1] + c[2] * x[2];
      e = std::max(e, norm(place(t.face, ab).p - flat));
    }
    return e;
  }

  Status refine(int32_t t, int depth) {
    if (depth > 4096) {
      return absl::InternalError("reconstruct_adaptive: bisection closure did not terminate");
    }
    while (true) {
      const int32_t a = tris_[t].v[0], b = tris_[t].v[1];
      const int32_t n = tris_[t].nbr[0];
      if (n < 0) {
        split_pair(t, -1);
        return absl::OkStatus();
      }
      if (refinement_edge_key(tris_[n].v[0], tris_[n].v[1]) == refinement_edge_key(a, b)) {
        split_pair(t, n);
        return absl::OkStatus();
      }
      SCANRIG_RETURN_IF_ERROR(refine(n, depth + 1));
    }
  }

  // Bisects t (and its neighbour n across the refinement edge, if any) at one shared midpoint.
  void split_pair(int32_t t, int32_t n) {
    const Tri T = tris_[t];
    const Vec2 ab_t = 0.5 * (T.ab[0] + T.ab[1]);
    Placed m = place(T.face, ab_t);
    Vec2 ab_n{};
    if (n >= 0) {
      const Tri& N = tris_[n];
      // N's refinement edge is (b, a) seen from N.
      ab_n = 0.5 * (N.ab[0] + N.ab[1]);
      if (N.face != T.face) {
        const Placed mn = place(N.face, ab_n);
        m.d = 0.5 * (m.d + mn.d);
        Vec3 pc, nc;
        control_point_and_normal(control_, normals_, T.face, ab_t.x, ab_t.y, &pc, &nc);
        m.p = pc + m.d * nc;
      }
    }
    const int32_t mid = add_vertex(m.p, {T.face, ab_t.x, ab_t.y, m.d});
    const int32_t c1 = split_one(t, mid, ab_t);  // (c, a, m), then c1 + 1 = (b, c, m)
    if (n >= 0) {
      const int32_t n0 = tris_[n].v[0];
      const int32_t d1 = split_one(n, mid, ab_n);  // the same for n = (n0, n1, n2)
      // The halves of the split edge: (a, m) is edge 1 of c1 and (m, b) edge 2 of c1 + 1; on
      // n's side (n0, m) is edge 1 of d1 and (m, n1) edge 2 of d1 + 1.
      if (n0 == T.v[1]) {  // n = (b, a, .): the orientations agree
        join(c1, 1, d1 + 1, 2);
        join(c1 + 1, 2, d1, 1);
      } else {
        join(c1, 1, d1, 1);
        join(c1 + 1, 2, d1 + 1, 2);
      }
    }
    ++bisections_;
  }

  // Replaces t by its two halves; returns the first's index (the second's is one more). The
  // halves' neighbours across the split edge are set by the caller.
  int32_t split_one(int32_t t, int32_t mid, Vec2 ab_mid) {
    const Tri T = tris_[t];
    tris_[t].alive = false;
    const int32_t c1 = static_cast<int32_t>(tris_.size()), c2 = c1 + 1;
    // (a, b, c) -> (c, a, m) and (b, c, m): refinement edges opposite the new vertex.
    tris_.push_back(Tri{{T.v[2], T.v[0], mid},
                        {T.ab[2], T.ab[0], ab_mid},
                        {T.nbr[2], -1, c2},
                        T.face,
                        T.depth + 1,
                        true,
                        0});
    tris_.push_back(Tri{{T.v[1], T.v[2], mid},
                        {T.ab[1], T.ab[2], ab_mid},
                        {T.nbr[1], c1, -1},
                        T.face,
                        T.depth + 1,
                        true,
                        0});
    repoint(T.nbr[2], T.v[2], T.v[0], c1);
    repoint(T.nbr[1], T.v[1], T.v[2], c2);
    ++alive_;
    return c1;
  }

  void emit(ReconstructedMesh& out, AdaptiveReport& report) const {
    TriangleMesh& mesh = out.mesh;
    mesh.positions = positions_;
    out.binding = binding_;
    std::vector<double>& disp = mesh.scalars["displacement_m"];
    disp.resize(binding_.size());
    for (size_t v = 0; v < binding_.size(); ++v) disp[v] = binding_[v].d;
    double worst = 0;
    mesh.faces.reserve(static_cast<size_t>(alive_));
    mesh.uvs.reserve(3 * static_cast<size_t>(alive_));
    mesh.uv_faces.reserve(static_cast<size_t>(alive_));
    for (size_t t = 0; t < tris_.size(); ++t) {
      if (!tris_[t].alive) continue;
      const Tri& T = tris_[t];
      mesh.faces.push_back({T.v[0], T.v[1], T.v[2]});
      const int32_t base = static_cast<int32_t>(mesh.uvs.size());
      for (int k = 0; k < 3; ++k)
        mesh.uvs.push_back(chart_point(control_, T.face, T.ab[k].x, T.ab[k].y));
      mesh.uv_faces.push_back({base, base + 1, base + 2});
      const double e = T.error;
      worst = std::max(worst, e);
      if (e > settings_.target_error_m && T.depth >= settings_.max_depth) {
        ++report.triangles_at_max_depth;
      }
    }
    report.triangles = mesh.face_count();
    report.vertices = mesh.vertex_count();
    report.bisections = bisections_;
    report.max_remaining_error_m = worst;
  }

  const TriangleMesh& control_;
  const std::vector<Vec3>& normals_;
  const DisplacementImage& image_;
  const AdaptiveSettings& settings_;
  std::vector<Vec3> positions_;
  std::vector<NormalVolumeCoordinates> binding_;
  std::vector<Tri> tris_;
  int64_t alive_ = 0;
  int64_t bisections_ = 0;
};

}  // namespace

StatusOr<ReconstructedMesh> reconstruct_adaptive(const TriangleMesh& control,
                                                 const DisplacementImage& image,
                                                 const AdaptiveSettings& settings,
                                                 AdaptiveReport* report) {
  const Stopwatch watch;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(validate_control_mesh(control));
  if (image.empty() || image.d_m.size() != static_cast<size_t>(image.width) * image.height) {
    return absl::InvalidArgumentError(
        "reconstruct: the displacement image is empty or inconsistent");
  }
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> normals, control_vertex_normals(control));
  ReconstructedMesh out;
  AdaptiveReport local;
  Refiner refiner(control, normals, image, settings);
  SCANRIG_RETURN_IF_ERROR(refiner.run(out, local));
  local.seconds = watch.seconds();
  if (report) *report = local;
  return out;
}

}  // namespace scanrig
