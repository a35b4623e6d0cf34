scanrig_test(io_test SOURCES ply_obj_test.cpp draco_file_test.cpp scan_extent_test.cpp LIBS scanrig_io)
