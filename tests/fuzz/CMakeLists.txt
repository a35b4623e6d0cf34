# Robustness of every reader of outside bytes (tests/fuzz/README.md).
#
# mutation_test (always built): seeded mutations of valid files through the mesh readers.
# fuzz_write_seeds (always built): writes the seed corpora in corpus/ with the project's writers.
# fuzz_<target> (SCANRIG_FUZZ=ON, clang): libFuzzer entry points under ASan + UBSan, built and
# run by deploy/fuzz.sh.

scanrig_test(fuzz_mutation_test SOURCES mutation_test.cpp LIBS scanrig_io)

if(SCANRIG_BUILD_TESTS)
  add_executable(fuzz_write_seeds write_seeds.cpp)
  target_include_directories(fuzz_write_seeds PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_link_libraries(fuzz_write_seeds PRIVATE scanrig_io scanrig_model scanrig_map_image_io
                                                 scanrig_settings scanrig_proto)
  scanrig_warnings(fuzz_write_seeds)
endif()

if(SCANRIG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SCANRIG_FUZZ needs clang (libFuzzer): CXX=clang++ CC=clang")
  endif()
  # target -> what it links (the reader and nothing it does not need)
  set(fuzz_libs_ply scanrig_io)
  set(fuzz_libs_obj scanrig_io)
  set(fuzz_libs_draco scanrig_io)
  set(fuzz_libs_landmarks scanrig_model)
  set(fuzz_libs_settings scanrig_settings)
  set(fuzz_libs_bvh scanrig_core absl::strings)  # bvh.cpp alone, not the retargeting
  set(fuzz_libs_displacement scanrig_map_image_io)
  set(fuzz_libs_template scanrig_model)
  set(fuzz_libs_submit_header scanrig_front_end scanrig_proto)
  foreach(target ply obj draco landmarks settings bvh displacement template submit_header)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_include_directories(fuzz_${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR})
    target_link_libraries(fuzz_${target} PRIVATE ${fuzz_libs_${target}})
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    scanrig_warnings(fuzz_${target})
  endforeach()
  # The worker's pre-check, as the worker runs it before the child decodes.
  target_sources(fuzz_draco PRIVATE ${CMAKE_SOURCE_DIR}/worker/daemon/scan_precheck.cpp)
  target_sources(fuzz_bvh PRIVATE ${CMAKE_SOURCE_DIR}/worker/geometry/animate/bvh.cpp)
endif()
