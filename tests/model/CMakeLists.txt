# Tests of model.
scanrig_test(model_skeleton_test
  SOURCES skeleton_test.cpp kinematics_test.cpp landmarks_test.cpp
  LIBS scanrig_model)
scanrig_test(model_mannequin_test SOURCES mannequin_test.cpp LIBS scanrig_model scanrig_mesh)
scanrig_test(model_mannequin_picture_test SOURCES mannequin_picture_test.cpp
  LIBS scanrig_model scanrig_mesh scanrig_render)
