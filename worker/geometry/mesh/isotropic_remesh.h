#pragma once
// Isotropic remeshing (Botsch & Kobbelt 2004): a polygonised implicit surface
// (mesh/polygonise.h) made into a mesh of about a given vertex count whose edge lengths follow
// a sizing field, with every vertex kept on the surface. Used for the mannequin's body and the
// scan's wrap.
#include <functional>

#include "core/vec.h"
#include "mesh/polygonise.h"

namespace scanrig {

/// What the remesher knows of the surface it samples.
struct RemeshSurface {
  /// A point near the surface moved onto it.
  std::function<Vec3(Vec3)> project;
  /// The wanted edge length at a point, up to one global scale (the remesher picks the scale
  /// that meets the vertex budget).
  std::function<double(Vec3)> edge_length_m;
};

/// The soup (closed, manifold) remeshed to about `target_vertices`: 12 rounds of split,
/// collapse, valence flips and tangential relaxation, then 6 of Delaunay flips and relaxation.
PolygonSoup remesh_isotropic(const PolygonSoup& soup, int target_vertices,
                             const RemeshSurface& surface);

}  // namespace scanrig
