# Tests of register.
scanrig_test(register_test
  SOURCES register_test.cpp face_warp_test.cpp medial_surface_test.cpp
  LIBS scanrig_register scanrig_model scanrig_mesh)
scanrig_test(register_synth_test
  SOURCES synth_register_test.cpp
  LIBS scanrig_register scanrig_synth scanrig_model scanrig_mesh)
