# Tests of synth.
scanrig_test(synth_test SOURCES synth_test.cpp LIBS scanrig_synth scanrig_model scanrig_mesh)
scanrig_test(garment_test SOURCES garment_test.cpp
             LIBS scanrig_synth scanrig_model scanrig_mesh scanrig_metrics nlohmann_json::nlohmann_json)
