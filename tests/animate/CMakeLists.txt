# Tests of animate.
scanrig_test(animate_test SOURCES bvh_test.cpp LIBS scanrig_animate)
