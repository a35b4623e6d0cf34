# Tests of animate.
