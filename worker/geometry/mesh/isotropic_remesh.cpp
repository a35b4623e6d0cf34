// Isotropic remeshing on OpenMesh: split, collapse, flip to valence 6, tangential relaxation
// onto the surface, Delaunay flips (mesh/isotropic_remesh.h).
#include "mesh/isotropic_remesh.h"

#include <spdlog/spdlog.h>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace scanrig {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- Isotropic remeshing on OpenMesh ---------------------------------------------------------
struct RemeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<RemeshTraits>;

Vec3 to_vec(const OpenMesh::Vec3d& p) { return {p[0], p[1], p[2]}; }
OpenMesh::Vec3d to_om(Vec3 p) { return {p.x, p.y, p.z}; }

class Remesher {
 public:
  Remesher(const RemeshSurface& surface, OMesh* mesh, double scale, size_t max_vertices)
      : surface_(surface), mesh_(*mesh), scale_(scale), max_vertices_(max_vertices) {
    mesh_.add_property(size_);
    update_sizes();
  }

  double target(Vec3 p) const { return scale_ * surface_.edge_length_m(p); }
  // The edge's target length: the mean of its ends' cached sizes (the field is smooth, and
  // evaluating it costs every part's distance).
  double target(OMesh::VertexHandle a, OMesh::VertexHandle b) const {
    return 0.5 * (mesh_.property(size_, a) + mesh_.property(size_, b));
  }
  void update_sizes() {
    for (const auto v : mesh_.vertices()) mesh_.property(size_, v) = target(pos(v));
  }
  Vec3 pos(OMesh::VertexHandle v) const { return to_vec(mesh_.point(v)); }

  // Stops at max_vertices_: a surface that will not hold its projection (a sliver, a field
  // flat where the midpoint lands) would otherwise be split without end.
  void split_long_edges() {
    for (size_t i = 0; i < mesh_.n_edges() && mesh_.n_vertices() < max_vertices_; ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted()) continue;
      const auto h = mesh_.halfedge_handle(e, 0);
      const auto a = mesh_.from_vertex_handle(h), b = mesh_.to_vertex_handle(h);
      if (distance(pos(a), pos(b)) > 4.0 / 3.0 * target(a, b)) {
        const Vec3 m = surface_.project(0.5 * (pos(a) + pos(b)));
        const auto v = mesh_.split(e, to_om(m));
        mesh_.property(size_, v) = target(m);
      }
    }
  }

  void collapse_short_edges() {
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted()) continue;
      for (int side = 0; side < 2; ++side) {
        const auto h = mesh_.halfedge_handle(e, side);
        const auto v0 = mesh_.from_vertex_handle(h), v1 = mesh_.to_vertex_handle(h);
        const double len = distance(pos(v0), pos(v1));
        const double t = target(v0, v1);
        if (len >= 0.8 * t) break;
        if (!mesh_.is_collapse_ok(h) || !collapse_keeps_shape(h, t)) continue;
        mesh_.collapse(h);
        break;
      }
    }
    mesh_.garbage_collection();
  }

  void equalize_valences() {
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted() || mesh_.is_boundary(e)) continue;
      const auto h0 = mesh_.halfedge_handle(e, 0), h1 = mesh_.halfedge_handle(e, 1);
      const auto a = mesh_.to_vertex_handle(h0), b = mesh_.to_vertex_handle(h1);
      const auto c = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0));
      const auto d = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1));
      const auto dev = [](int v) { return std::abs(v - 6); };
      const int va = static_cast<int>(mesh_.valence(a)), vb = static_cast<int>(mesh_.valence(b));
      const int vc = static_cast<int>(mesh_.valence(c)), vd = static_cast<int>(mesh_.valence(d));
      const int before = dev(va) + dev(vb) + dev(vc) + dev(vd);
      const int after = dev(va - 1) + dev(vb - 1) + dev(vc + 1) + dev(vd + 1);
      if (after < before && va > 3 && vb > 3 && flip_is_sound(h0)) mesh_.flip(e);
    }
  }

  // Flips every edge whose opposite angles sum to more than pi (Delaunay): it raises the
  // smallest angle of the pair.
  int delaunay_flips() {
    int flips = 0;
    for (size_t i = 0; i < mesh_.n_edges(); ++i) {
      const OMesh::EdgeHandle e(static_cast<int>(i));
      if (mesh_.status(e).deleted() || mesh_.is_boundary(e)) continue;
      const auto h0 = mesh_.halfedge_handle(e, 0), h1 = mesh_.halfedge_handle(e, 1);
      const Vec3 a = pos(mesh_.to_vertex_handle(h0)), b = pos(mesh_.to_vertex_handle(h1));
      const Vec3 c = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0)));
      const Vec3 d = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1)));
      const auto angle = [](Vec3 apex, Vec3 p, Vec3 q) {
        return std::acos(std::clamp(dot(normalized(p - apex), normalized(q - apex)), -1.0, 1.0));
      };
      if (angle(c, a, b) + angle(d, a, b) <= kPi + 1e-6) continue;
      const int va = static_cast<int>(mesh_.valence(mesh_.to_vertex_handle(h0)));
      const int vb = static_cast<int>(mesh_.valence(mesh_.to_vertex_handle(h1)));
      if (va <= 3 || vb <= 3 || !flip_is_sound(h0)) continue;
      mesh_.flip(e);
      ++flips;
    }
    return flips;
  }

  // Moves each vertex towards the centroid of its neighbours within the tangent plane, then
  // back onto the surface.
  void tangential_relaxation() {
    mesh_.update_face_normals();
    mesh_.update_vertex_normals();
    std::vector<Vec3> next(mesh_.n_vertices());
    for (const auto v : mesh_.vertices()) {
      Vec3 c{};
      int n = 0;
      for (const auto w : mesh_.vv_range(v)) {
        c += pos(w);
        ++n;
      }
      const Vec3 p = pos(v);
      if (n == 0) {
        next[v.idx()] = p;
        continue;
      }
      c = c / n;
      const Vec3 nv = to_vec(mesh_.normal(v));
      const Vec3 delta = c - p;
      next[v.idx()] = surface_.project(p + delta - dot(delta, nv) * nv);
    }
    for (const auto v : mesh_.vertices()) mesh_.set_point(v, to_om(next[v.idx()]));
    update_sizes();
  }

 private:
  // Collapsing v0 into v1 must not create an edge longer than the split threshold nor turn a
  // face over.
  bool collapse_keeps_shape(OMesh::HalfedgeHandle h, double t) const {
    const auto v0 = mesh_.from_vertex_handle(h), v1 = mesh_.to_vertex_handle(h);
    const Vec3 p1 = pos(v1);
    for (const auto w : mesh_.vv_range(v0)) {
      if (distance(pos(w), p1) > 4.0 / 3.0 * t) return false;
    }
    for (const auto f : mesh_.vf_range(v0)) {
      std::array<Vec3, 3> tri;
      bool has_v1 = false;
      int k = 0;
      for (const auto w : mesh_.fv_range(f)) {
        if (w == v1) has_v1 = true;
        tri[k++] = pos(w);
      }
      if (has_v1) continue;  // this face disappears
      const Vec3 n_old = cross(tri[1] - tri[0], tri[2] - tri[0]);
      k = 0;
      for (const auto w : mesh_.fv_range(f)) {
        if (w == v0) tri[k] = p1;
        ++k;
      }
      const Vec3 n_new = cross(tri[1] - tri[0], tri[2] - tri[0]);
      if (dot(normalized(n_old), normalized(n_new)) < 0.5) return false;
    }
    return true;
  }

  // The flip of h's edge is topologically allowed and both new triangles face the way the old
  // pair did.
  bool flip_is_sound(OMesh::HalfedgeHandle h0) const {
    const auto e = mesh_.edge_handle(h0);
    if (!mesh_.is_flip_ok(e)) return false;
    const auto h1 = mesh_.opposite_halfedge_handle(h0);
    const Vec3 a = pos(mesh_.to_vertex_handle(h0)), b = pos(mesh_.to_vertex_handle(h1));
    const Vec3 c = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0)));
    const Vec3 d = pos(mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1)));
    // Faces (b, a, c) and (a, b, d) become (c, d, a)... written out with their orientation:
    // old f0 = (b, a, c), f1 = (a, b, d); new g0 = (c, d, b)?  Use normals instead of order.
    const Vec3 n_old = normalized(cross(a - b, c - b)) + normalized(cross(b - a, d - a));
    const Vec3 g0 = cross(d - c, a - c);  // triangle (c, d, a)
    const Vec3 g1 = cross(c - d, b - d);  // triangle (d, c, b)
    const double area_min = 1e-12;
    if (norm(g0) < area_min || norm(g1) < area_min) return false;
    return dot(normalized(g0), n_old) > 0.2 && dot(normalized(g1), n_old) > 0.2;
  }

  const RemeshSurface& surface_;
  OMesh& mesh_;
  double scale_;
  size_t max_vertices_;
  OpenMesh::VPropHandleT<double> size_;
};

}  // namespace

PolygonSoup remesh_isotropic(const PolygonSoup& soup, int target_vertices,
                             const RemeshSurface& surface) {
  OMesh mesh;
  std::vector<OMesh::VertexHandle> vh(soup.positions.size());
  for (size_t i = 0; i < soup.positions.size(); ++i)
    vh[i] = mesh.add_vertex(to_om(soup.positions[i]));
  int rejected = 0;
  for (const Face& f : soup.faces) {
    if (!mesh.add_face(vh[f[0]], vh[f[1]], vh[f[2]]).is_valid()) ++rejected;
  }
  if (rejected > 0) spdlog::warn("remesh: {} polygoniser faces were not manifold", rejected);

  // Global scale of the sizing field for the vertex budget: an isotropic mesh with edge length
  // s has about 4 A / (sqrt(3) s^2) faces on area A, and V ~ F / 2 on a closed surface.
  // Every 8th face, weighted 8x: an estimate is all the budget needs.
  double density = 0;  // integral of 1 / s^2 over the surface
  for (const auto f : mesh.faces()) {
    if (f.idx() % 8 != 0) continue;
    std::array<Vec3, 3> t;
    int k = 0;
    for (const auto v : mesh.fv_range(f)) t[k++] = to_vec(mesh.point(v));
    const double area = 0.5 * norm(cross(t[1] - t[0], t[2] - t[0]));
    const double s = surface.edge_length_m((t[0] + t[1] + t[2]) / 3.0);
    density += 8.0 * area / (s * s);
  }
  const double predicted = 0.5 * 4.0 / std::sqrt(3.0) * density;
  const double scale = std::sqrt(predicted / target_vertices);
  spdlog::debug("remesh: sizing scale {:.3f}", scale);

  Remesher r(surface, &mesh, scale,
             soup.positions.size() + 8 * static_cast<size_t>(target_vertices));
  for (int it = 0; it < 12; ++it) {
    r.split_long_edges();
    r.collapse_short_edges();
    r.equalize_valences();
    r.tangential_relaxation();
  }
  for (int it = 0; it < 6; ++it) {
    r.delaunay_flips();
    r.tangential_relaxation();
  }
  r.delaunay_flips();
  mesh.garbage_collection();

  PolygonSoup out;
  out.positions.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) out.positions.push_back(to_vec(mesh.point(v)));
  for (const auto f : mesh.faces()) {
    Face g;
    int k = 0;
    for (const auto v : mesh.fv_range(f)) g[k++] = v.idx();
    out.faces.push_back(g);
  }
  return out;
}

}  // namespace scanrig
