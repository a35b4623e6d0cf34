# Tests of reconstruct.
