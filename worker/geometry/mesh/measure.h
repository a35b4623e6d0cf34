#pragma once
// Simple global measures of meshes and clouds: bounds, areas, edge lengths.
#include <span>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace scanrig {

Bounds compute_bounds(std::span<const Vec3> points);
Bounds compute_bounds(const TriangleMesh& mesh);  ///< over all positions
Bounds compute_bounds(const PointCloud& cloud);

/// Area of each face, m^2.
std::vector<double> face_areas(const TriangleMesh& mesh);
/// Total surface area, m^2.
double surface_area(const TriangleMesh& mesh);

/// Mean length of the mesh's unique (undirected) edges, m; 0 for a mesh without faces.
/// The fit and map stages scale their search radii by it.
double mean_edge_length(const TriangleMesh& mesh);

}  // namespace scanrig
