# Tests of reconstruct (paper section 5 end, 6.3), end to end with map and metrics.
scanrig_test(reconstruct_test SOURCES reconstruct_test.cpp
  LIBS scanrig_reconstruct scanrig_map scanrig_metrics)
