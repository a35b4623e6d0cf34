# Tests of metrics (paper section 6.1).
scanrig_test(metrics_test SOURCES metrics_test.cpp LIBS scanrig_metrics)
