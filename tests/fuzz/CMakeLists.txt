# Robustness of the readers against hostile bytes.
#
# mutation_test (always built): seeded mutations of valid files through every reader.
# fuzz_<reader> (SCANRIG_FUZZ=ON with clang): libFuzzer entry points, e.g.
#   CXX=clang++ cmake -B build-fuzz -G Ninja -DSCANRIG_FUZZ=ON -DSCANRIG_SANITIZE=ON
#   cmake --build build-fuzz --target fuzz_ply && build-fuzz/tests/fuzz/fuzz_ply corpus/
option(SCANRIG_FUZZ "Build libFuzzer targets for the readers (needs clang)" OFF)

scanrig_test(fuzz_mutation_test SOURCES mutation_test.cpp LIBS scanrig_io)

if(SCANRIG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "SCANRIG_FUZZ needs clang (libFuzzer); fuzz targets are not built")
  else()
    foreach(reader ply obj draco)
      add_executable(fuzz_${reader} fuzz_${reader}.cpp)
      target_link_libraries(fuzz_${reader} PRIVATE scanrig_io)
      target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
      target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
      scanrig_warnings(fuzz_${reader})
    endforeach()
  endif()
endif()
