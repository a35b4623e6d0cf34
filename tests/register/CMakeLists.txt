# Tests of register.
scanrig_test(register_test
  SOURCES register_test.cpp face_warp_test.cpp medial_surface_test.cpp
  LIBS scanrig_register scanrig_model scanrig_mesh)
