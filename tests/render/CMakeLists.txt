scanrig_test(render_test SOURCES render_test.cpp LIBS scanrig_render)
