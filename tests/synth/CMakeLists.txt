# Tests of synth.
