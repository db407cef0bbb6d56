# regolith: batch DEM studies of a lugged rover wheel on lunar regolith.
cmake_minimum_required(VERSION 3.25)
project(regolith VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(REGOLITH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(REGOLITH_NATIVE "Tune for this CPU (-march=native); results may then differ in the last bits from a portable build" OFF)
option(REGOLITH_BUILD_TESTS "Build the GoogleTest suites" ON)
option(REGOLITH_BUILD_BENCH "Build the Google Benchmark binary under bench/" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Werror)
# -fno-math-errno lets sqrt vectorise; -ffp-contract=off keeps the scalar and vector
# paths (and every thread count) on the same rounding, which bit-identical results need.
# -fopenmp-simd honours `#pragma omp simd` on the force pass (no OpenMP runtime is linked).
add_compile_options(-fno-math-errno -ffp-contract=off -fopenmp-simd)
if(REGOLITH_NATIVE)
  add_compile_options(-march=native)
endif()
if(REGOLITH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Ceres REQUIRED)
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY xxhash REQUIRED)

add_subdirectory(dem)
add_subdirectory(db)
add_subdirectory(fitting)
add_subdirectory(reports)
add_subdirectory(runner)

if(REGOLITH_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(REGOLITH_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ skipped (regolith bench still works)")
  endif()
endif()
