# Module mesh: the surface types and the basic geometry/topology every stage uses.
scanrig_library(scanrig_mesh
  SOURCES validate.cpp triangle_geometry.cpp normals.cpp measure.cpp topology.cpp subdivide.cpp
          sample.cpp primitives.cpp openmesh_adapter.cpp
          pelt_uv.cpp pelt_seams.cpp pelt_chart.cpp pelt_start.cpp pelt_arap.cpp pelt_refine.cpp
          regions.cpp tangents.cpp polygonise.cpp isotropic_remesh.cpp wrap.cpp
  DEPS scanrig_core absl::strings OpenMeshCore
  PRIVATE_DEPS Eigen3::Eigen spdlog::spdlog)
