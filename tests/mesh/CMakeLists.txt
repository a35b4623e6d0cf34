scanrig_test(mesh_test
  SOURCES validate_test.cpp triangle_geometry_test.cpp primitives_normals_test.cpp
          topology_test.cpp subdivide_test.cpp sample_test.cpp wrap_test.cpp
  LIBS scanrig_mesh)
