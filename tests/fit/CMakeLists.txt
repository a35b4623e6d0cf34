# Tests of fit (paper section 4).
scanrig_test(fit_shape_model_test SOURCES shape_model_test.cpp
  LIBS scanrig_fit scanrig_io scanrig_metrics)
scanrig_test(fit_test SOURCES fit_test.cpp LIBS scanrig_fit scanrig_io scanrig_metrics)
scanrig_test(fit_subject_test SOURCES fit_subject_test.cpp
  LIBS scanrig_fit scanrig_register scanrig_synth scanrig_io scanrig_metrics scanrig_model)
