#pragma once
// The pelt UV layout's shared pieces (mesh/pelt_uv.h has the algorithm): a triangle in its own
// plane, the chart's Jacobians and injectivity checks, the cotangent Laplacian, and the stages
// flatten_disk chains, each in its own file: the starts (pelt_start.cpp: LSCM, Tutte), ARAP
// (pelt_arap.cpp) and the symmetric Dirichlet refinement (pelt_refine.cpp). Internal to the
// mesh module: only the pelt_*.cpp files include it (it brings Eigen's sparse matrices).
#include <Eigen/Sparse>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/status.h"
#include "mesh/pelt_uv.h"
#include "mesh/triangle_mesh.h"

namespace scanrig::pelt_detail {

inline constexpr double kPi = 3.14159265358979323846;

/// The undirected edge (a, b) as one key.
uint64_t edge_key(int32_t a, int32_t b);
/// `a` turned by +90 degrees.
Vec2 perp(Vec2 a);
double signed_area(Vec2 a, Vec2 b, Vec2 c);

struct Triangle2 {
  std::array<Vec2, 3> g;  // gradients of the barycentric basis functions
  double area = 0;
  std::array<Vec2, 3> p;  // local isometric coordinates
};

/// Every face in its own plane (lengths and angles kept); a degenerate face has area 0.
std::vector<Triangle2> local_triangles(const TriangleMesh& mesh);
/// 2x2 singular values of J = [[a, b], [c, d]] (closed form).
std::pair<double, double> singular_values(double a, double b, double c, double d);
/// Jacobian of the map from the local triangle to UV.
std::array<double, 4> jacobian(const Triangle2& t, const std::array<Vec2, 3>& q);
/// Boundary half-edges of a UV indexing (edges used by one face only).
std::vector<Edge> uv_boundary_edges(const std::vector<Face>& uv_faces);
int count_boundary_crossings(const std::vector<Vec2>& uv, const std::vector<Edge>& boundary);
int count_flips(const std::vector<Vec2>& uv, const std::vector<Face>& uv_faces);
UvChartStats chart_stats(const std::vector<Triangle2>& tris, const std::vector<Vec2>& uv,
                         const std::vector<Face>& uv_faces);
/// No flipped triangle and no boundary crossing.
bool injective(const std::vector<Vec2>& uv, const CutMesh& cut, const std::vector<Edge>& boundary);

using SpMat = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

/// The gradient-form Laplacian K = sum_t A_t g_i . g_j (the cotangent Laplacian), UV-indexed.
void add_laplacian(const std::vector<Triangle2>& tris, const std::vector<Face>& uv_faces,
                   int offset, Triplets* out);

/// Least-squares conformal map with two pinned boundary vertices (pelt_start.cpp).
StatusOr<std::vector<Vec2>> lscm(const TriangleMesh& mesh, const CutMesh& cut,
                                 const std::vector<Triangle2>& tris);
/// Mean-value Tutte embedding with the boundary on a circle of the boundary's length
/// (pelt_start.cpp).
StatusOr<std::vector<Vec2>> tutte(const TriangleMesh& mesh, const CutMesh& cut);

struct ArapResult {
  std::vector<Vec2> uv;
  int iterations = 0;
  int guarded_steps = 0;
  int best_iteration = 0;   // the iterate returned (the best injective one)
  int final_crossings = 0;  // boundary crossings of the last iterate
  bool valid = false;       // some iterate was injective
  std::string termination;
  double energy = 0;
};

/// ARAP local/global iterations from an injective start; a step that breaks injectivity is
/// rejected and ends the iterations (pelt_arap.cpp).
StatusOr<ArapResult> arap(const std::vector<Triangle2>& tris, const CutMesh& cut,
                          std::vector<Vec2> uv, const PeltSettings& settings, bool guard);

struct RefineResult {
  std::vector<Vec2> uv;
  int iterations = 0;
  int crossing_backtracks = 0;  // steps shortened because the boundary would cross itself
  std::string termination;
  double energy = 0;
};

/// Symmetric Dirichlet minimisation by projected Newton from an injective chart; every
/// iterate stays injective (pelt_refine.cpp).
StatusOr<RefineResult> symmetric_dirichlet(const std::vector<Triangle2>& tris, const CutMesh& cut,
                                           std::vector<Vec2> uv, const PeltSettings& settings);

}  // namespace scanrig::pelt_detail
