scanrig_test(mesh_test SOURCES validate_test.cpp LIBS scanrig_mesh)
