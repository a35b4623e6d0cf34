# Tests of map (paper section 5). procedural.h (sphere with a single-chart UV, synthetic detail)
# is shared with tests/reconstruct, tests/metrics and tests/bench.
scanrig_test(map_test SOURCES map_test.cpp LIBS scanrig_map scanrig_reconstruct scanrig_metrics)
# Everything that links OpenImageIO (0.4 s start-up per test case) in one small binary.
scanrig_test(image_io_test SOURCES image_io_test.cpp
  LIBS scanrig_map_image_io scanrig_map scanrig_reconstruct)
scanrig_test(residual_layer_test SOURCES residual_layer_test.cpp
  LIBS scanrig_map scanrig_reconstruct scanrig_metrics)
scanrig_test(vector_displacement_test SOURCES vector_displacement_test.cpp
  LIBS scanrig_map scanrig_reconstruct)
