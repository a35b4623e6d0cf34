# Tests of model.
scanrig_test(model_skeleton_test
  SOURCES skeleton_test.cpp kinematics_test.cpp landmarks_test.cpp
  LIBS scanrig_model)
scanrig_test(model_mannequin_test SOURCES mannequin_test.cpp LIBS scanrig_model scanrig_mesh)
scanrig_test(model_mannequin_picture_test SOURCES mannequin_picture_test.cpp
  LIBS scanrig_model scanrig_mesh scanrig_render)
scanrig_test(model_pelt_uv_test SOURCES pelt_uv_test.cpp LIBS scanrig_mesh)
scanrig_test(model_template_test SOURCES template_test.cpp
  LIBS scanrig_model scanrig_mesh TinyGLTF::TinyGLTF)
scanrig_test(model_template_cache_test SOURCES template_cache_test.cpp LIBS scanrig_model)
scanrig_test(model_makehuman_test SOURCES makehuman_test.cpp LIBS scanrig_model scanrig_mesh)
