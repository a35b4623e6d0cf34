scanrig_test(core_test SOURCES status_test.cpp vec_test.cpp LIBS scanrig_core)
