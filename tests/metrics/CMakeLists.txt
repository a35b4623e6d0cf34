# Tests of metrics.
