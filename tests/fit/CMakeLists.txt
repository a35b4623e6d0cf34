# Tests of fit.
