# Tests of map (paper section 5). procedural.h (sphere with a single-chart UV, synthetic detail)
# is shared with tests/reconstruct, tests/metrics and tests/bench.
scanrig_test(map_test SOURCES map_test.cpp LIBS scanrig_map scanrig_reconstruct scanrig_metrics)
