scanrig_test(core_test SOURCES status_test.cpp vec_test.cpp file_io_test.cpp LIBS scanrig_core)
# Its own binary: it changes malloc's settings for the whole process.
scanrig_test(core_huge_page_heap_test SOURCES huge_page_heap_test.cpp LIBS scanrig_core)
