# One folder per module; integration/, fuzz/ and bench/ beside them.
#
# scanrig_test(NAME SOURCES ... LIBS ... [LABELS ...]): a GoogleTest executable whose cases
# ctest runs one by one. Discovery happens when ctest runs (PRE_TEST), not at build time, so a
# build does not start every test binary.
function(scanrig_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE SCANRIG_SHARED_DATA_DIR="${SCANRIG_SHARED_DATA_DIR}"
                                             SCANRIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  scanrig_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# scanrig_benchmark(NAME SOURCES ... LIBS ...): a separate executable that prints a table.
# Never run by ctest: speed targets are checked by running these by hand.
function(scanrig_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  if(SCANRIG_BUILD_BENCHMARKS)
    add_executable(${name} ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS})
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
    target_compile_definitions(${name} PRIVATE SCANRIG_SHARED_DATA_DIR="${SCANRIG_SHARED_DATA_DIR}")
    scanrig_warnings(${name})
  endif()
endfunction()

foreach(module core mesh io model synth register fit map reconstruct metrics render animate pipeline
               contract server worker telemetry integration fuzz bench)
  add_subdirectory(${module})
endforeach()
