# Tests of model.
scanrig_test(model_skeleton_test
  SOURCES skeleton_test.cpp kinematics_test.cpp landmarks_test.cpp
  LIBS scanrig_model)
