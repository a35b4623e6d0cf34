scanrig_test(core_test SOURCES status_test.cpp vec_test.cpp file_io_test.cpp LIBS scanrig_core)
