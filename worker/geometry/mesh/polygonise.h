#pragma once
// An implicit surface made into triangles: a scalar field sampled on a regular grid
// (negative inside) polygonised by marching tetrahedra on the Kuhn triangulation, which is
// closed and 2-manifold when no sample is exactly zero (a zero sample is nudged outside).
// Used for the mannequin's body (model/mannequin.h) and the scan's wrap (mesh/wrap.h); the
// isotropic remesher (mesh/isotropic_remesh.h) turns the result into a control-resolution mesh.
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Samples at origin + spacing_m * (i, j, k), i fastest.
struct ScalarGrid {
  Vec3 origin{};
  double spacing_m = 0;
  int nx = 0, ny = 0, nz = 0;
  std::vector<float> values;

  int64_t index(int i, int j, int k) const { return (static_cast<int64_t>(k) * ny + j) * nx + i; }
};

/// Triangles without attributes, as the polygoniser and the remesher exchange them.
struct PolygonSoup {
  std::vector<Vec3> positions;
  std::vector<Face> faces;
};

/// The zero set of the grid's piecewise-linear interpolant on the Kuhn (6 tetrahedra per cube)
/// triangulation, each triangle facing the positive side.
PolygonSoup marching_tetrahedra(const ScalarGrid& grid);

/// Keeps the faces of the largest vertex-connected component and drops unused vertices.
PolygonSoup largest_component(const PolygonSoup& in);

}  // namespace scanrig
