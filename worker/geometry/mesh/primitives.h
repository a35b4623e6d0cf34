#pragma once
// Procedural closed, manifold, consistently oriented (counter-clockwise seen from outside)
// shapes for tests and synthetic data. No UVs; call compute_vertex_normals for normals.
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// Icosahedron subdivided `subdivisions` times (1-to-4, new vertices projected onto the
/// sphere): a regular triangulation, 10 * 4^s + 2 vertices, 20 * 4^s faces, centred at origin.
TriangleMesh icosphere(int subdivisions, double radius = 1.0);

/// Axis-aligned cube of edge length `size` centred at the origin: 8 vertices, 12 triangles.
TriangleMesh cube(double size = 1.0);

/// Torus around the y axis: ring radius `major_radius`, tube radius `minor_radius`,
/// major_segments x minor_segments quads split into triangles (genus 1, Euler characteristic 0).
TriangleMesh torus(double major_radius = 1.0, double minor_radius = 0.25, int major_segments = 32,
                   int minor_segments = 16);

/// Capsule along the y axis: a cylinder of radius `radius` and length `cylinder_length`
/// (from y = -L/2 to L/2) capped by hemispheres. `segments` around the axis, `cap_rings` rings
/// per hemisphere (pole excluded), `cylinder_rings` >= 1 quad rings along the cylinder.
TriangleMesh capsule(double radius = 0.1, double cylinder_length = 0.3, int segments = 24,
                     int cap_rings = 6, int cylinder_rings = 4);

}  // namespace scanrig
