# Tests of bench.
scanrig_benchmark(metrics_bench SOURCES metrics_bench.cpp LIBS scanrig_metrics)
scanrig_benchmark(io_bench SOURCES io_bench.cpp LIBS scanrig_io)
scanrig_benchmark(fit_bench SOURCES fit_bench.cpp LIBS scanrig_fit)
