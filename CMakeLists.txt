cmake_minimum_required(VERSION 3.25)
project(scanrig VERSION 0.1.0 LANGUAGES CXX)

# ---- Options -------------------------------------------------------------------------------
option(SCANRIG_WERROR "Treat compiler warnings as errors in scanrig's own targets" ON)
option(SCANRIG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SCANRIG_TSAN "Build with ThreadSanitizer (not with SCANRIG_SANITIZE; tests/tsan.supp)" OFF)
option(SCANRIG_BUILD_TESTS "Build the unit and integration tests" ON)
option(SCANRIG_BUILD_BENCHMARKS "Build the benchmark executables (tests/bench)" ON)
option(SCANRIG_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang; deploy/fuzz.sh)" OFF)
option(SCANRIG_UNITY_BUILD
       "Compile each module's sources in batches (CMake unity builds): a first build in far less CPU, an incremental one recompiles a whole batch (deploy/demo.sh turns it on for a new build folder)"
       OFF)
set(SCANRIG_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data"
    CACHE PATH "Real test data (statue scans, MakeHuman base model, BVH); tests skip where absent")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Release: the geometry tests run real fits and maps, which are slow at -O0.
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

if(SCANRIG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # The instrumentation makes GCC 12's flow analysis report OpenMesh's own property vectors as
  # "maybe uninitialized" (inside <vector>); the sanitizers check that for real at run time.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  # Eigen switches to its own aligned allocator under __SANITIZE_ADDRESS__, while the prebuilt
  # libceres.a uses glibc's (16-byte aligned on x86-64): the two instantiations of the same inline
  # functions then pair one's malloc with the other's free. Keep ours on glibc's too.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(SCANRIG_TSAN)
  if(SCANRIG_SANITIZE)
    message(FATAL_ERROR "SCANRIG_TSAN and SCANRIG_SANITIZE exclude each other: one build folder each")
  endif()
  # -g1: line tables only, so a report names the lines without the cost of full debug info.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=thread)
  # As under SCANRIG_SANITIZE, the instrumentation misleads GCC 12's flow analysis (a
  # std::optional<TenantId> in ListQuery "maybe uninitialized"); TSan's run is the check.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()
if(SCANRIG_FUZZ)
  # Coverage instrumentation in every library, not only in the fuzz entry points: libFuzzer is
  # guided by the edges it sees, and the readers are in the libraries.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ---- Dependencies (all Debian 12 packages; see deploy/install-deps.sh) ------------------------
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(OpenMesh CONFIG REQUIRED)  # no version file on Debian: do not ask for one
find_package(draco CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(nanoflann 1.4 CONFIG REQUIRED)
find_package(Ceres 2.1 CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(TinyGLTF 2.7 CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)
find_package(CLI11 2.1 CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
# OpenImageIO's CMake config is broken on Debian 12 (missing tools, opencv4 include): pkg-config.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# cpp-httplib ships no CMake config on Debian; its pkg-config file carries the feature macros
# (OpenSSL, zlib, brotli) the compiled library was built with, which every includer must share.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# ---- Per-target conventions ----------------------------------------------------------------
# Warnings are per target so that third-party code and generated protos keep their own.
function(scanrig_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic)
  if(SCANRIG_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# scanrig_library(NAME SOURCES ... DEPS ...): one static library per module, includes by path
# from worker/geometry (e.g. #include "mesh/triangle_mesh.h").
function(scanrig_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  scanrig_warnings(${name})
endfunction()

add_subdirectory(proto)
# A first build spends most of its time parsing the same headers (CLI11, nlohmann/json, Eigen,
# spdlog, gRPC) in every source file; a unity build parses them once per batch of a module's
# files. Not for the generated protos (their own file-level names) nor the tests.
set(CMAKE_UNITY_BUILD ${SCANRIG_UNITY_BUILD})
set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
if(SCANRIG_UNITY_BUILD AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # A source file included into a batch counts as a header to GCC, which then flags a class of
  # that file whose member's type is in its anonymous namespace (the pimpl classes' Impl).
  add_compile_options(-Wno-subobject-linkage)
endif()
add_subdirectory(telemetry)  # metrics endpoints of the front end and the worker
add_subdirectory(worker)
add_subdirectory(server)
add_subdirectory(client)
set(CMAKE_UNITY_BUILD OFF)

# What deploy/demo.sh runs: the CLI (with its command modules), the front end and the worker.
add_custom_target(demo DEPENDS scanrig scanrig-server scanrig-worker scanrig-runner)

if(SCANRIG_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
