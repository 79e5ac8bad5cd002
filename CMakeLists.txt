cmake_minimum_required(VERSION 3.25)
project(polymorph VERSION 0.1.0 LANGUAGES C CXX)

option(POLYMORPH_STRICT "Treat warnings as errors" OFF)
option(POLYMORPH_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(POLYMORPH_BUILD_TESTS "Build the test suite" ON)
option(POLYMORPH_BUILD_BENCH "Build the benchmarks (tests/bench)" OFF)
option(POLYMORPH_BUILD_SERVER "Build polymorphd" ON)
option(POLYMORPH_FUZZ "Build libFuzzer harnesses (needs clang)" OFF)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
find_program(POLYMORPH_CCACHE ccache)
if(POLYMORPH_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${POLYMORPH_CCACHE})
endif()

# Every dependency comes from a Debian package.
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(draco REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
# Header-only CGAL for exact (filtered) geometric predicates.
find_package(CGAL REQUIRED)
if(NOT EXISTS /usr/include/tiny_gltf.h)
  find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
endif()

# Compiler flags shared by every polymorph target (no global flags).
add_library(polymorph_flags INTERFACE)
target_compile_features(polymorph_flags INTERFACE cxx_std_20)
target_compile_options(polymorph_flags INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${POLYMORPH_STRICT}>:-Werror>)
if(POLYMORPH_FUZZ)
  # Instrument everything for coverage; the harnesses add the libFuzzer main.
  target_compile_options(polymorph_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(POLYMORPH_SANITIZE)
  target_compile_options(polymorph_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(polymorph_flags INTERFACE -fsanitize=address,undefined)
endif()

# Where the shared real-mesh corpus lives (tests and benchmarks read it; CI has it too).
set(POLYMORPH_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the shared test meshes")

add_subdirectory(engine)
add_subdirectory(cli)
if(POLYMORPH_BUILD_SERVER AND EXISTS ${CMAKE_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(POLYMORPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POLYMORPH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
