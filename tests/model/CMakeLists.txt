# Tests of model.
scanrig_test(model_pelt_uv_test SOURCES pelt_uv_test.cpp LIBS scanrig_mesh)
