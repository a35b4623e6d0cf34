# Tests of pipeline: report.json serialisation.
scanrig_test(pipeline_report_json_test SOURCES report_json_test.cpp
  LIBS scanrig_pipeline scanrig_register scanrig_model nlohmann_json::nlohmann_json)
