# Tests of animate.
scanrig_test(animate_test SOURCES bvh_test.cpp retarget_test.cpp animate_detail_test.cpp test_pelt.cpp
             LIBS scanrig_animate scanrig_model Eigen3::Eigen)
