cmake_minimum_required(VERSION 3.20)
project(slidewave VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: a newcomer's first build must be the fast one.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(SLIDEWAVE_NATIVE "Tune for the build machine (-march=native)" OFF)
option(SLIDEWAVE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SLIDEWAVE_BUILD_BENCH "Build slidewave-bench" ON)
# A checked build for the tests (scripts/sanitize, tests/sanitizers/README.md), e.g.
# "address,undefined" or "thread"; several times slower, never for measuring speed.
# Every error is fatal, so that a test meeting a report fails instead of passing.
set(SLIDEWAVE_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), e.g. address,undefined")

add_compile_options(-Wall -Wextra)
if(SLIDEWAVE_NATIVE)
  add_compile_options(-march=native)
endif()
if(SLIDEWAVE_SANITIZE)
  # -Wno-maybe-uninitialized: g++ 12 warns inside libstdc++'s <regex> and <functional>
  # when sanitizers are on (and only then).
  add_compile_options(-fsanitize=${SLIDEWAVE_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${SLIDEWAVE_SANITIZE})
endif()

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

add_subdirectory(solver)
add_subdirectory(proto)
add_subdirectory(server)

if(SLIDEWAVE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(SLIDEWAVE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
