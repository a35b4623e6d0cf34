# Tests of the job's contract library (proto/contract): the per-level table, the retry rule.
scanrig_test(contract_test
  SOURCES level_report_test.cpp
  LIBS scanrig_proto scanrig_contract)
