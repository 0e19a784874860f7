cmake_minimum_required(VERSION 3.20)
project(tsrl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# No -march=native: one binary runs on every machine of a cluster. The torch-free dense kernel
# picks AVX-512, AVX2 or baseline x86-64 at run time (lib/core/infer/dense.h), so results are
# identical on one machine and can differ in the last bits across instruction sets
# (docs/running.md §9).
# -Wno-restrict: GCC 12 false positives inside std::string operator+ (GCC bug 105329).
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-restrict)

option(TSRL_WITH_TORCH "Build the torch library (networks, PPO) and its tests" ON)
option(TSRL_BUILD_TESTS "Build the test binaries" ON)
option(TSRL_BUILD_BENCH "Define the benchmarks (built by make bench, not by make or make test)" ON)
option(TSRL_PRECOMPILE_TORCH "Precompile torch/torch.h for the torch library and its tests" ON)
option(TSRL_BUILD_PYTHON "Build the Python module tsrl (build/python, docs/python.md)" ON)

find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CURL REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
if(TSRL_WITH_TORCH)
  find_package(Torch REQUIRED)
endif()

# Version, git commit and build type, regenerated on every build (written only when changed).
set(TSRL_BUILD_INFO_CPP ${CMAKE_BINARY_DIR}/generated/build_info.cpp)
add_custom_target(tsrl_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${TSRL_BUILD_INFO_CPP}
          -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
          -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${TSRL_BUILD_INFO_CPP}
  COMMENT "build info")

add_subdirectory(lib/core)
if(TSRL_WITH_TORCH)
  add_subdirectory(lib/learn)
endif()
add_subdirectory(apps/tsrl)
if(TSRL_BUILD_PYTHON)
  add_subdirectory(apps/python)
endif()

if(TSRL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# `make bench` builds this target (empty with TSRL_BUILD_BENCH=OFF: bench.sh then runs what it finds).
add_custom_target(tsrl_benchmarks)
if(TSRL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  # Not part of the default build: `make bench` builds the target tsrl_benchmarks, and `make
  # test` (CI) does not spend its build time on them.
  add_subdirectory(bench EXCLUDE_FROM_ALL)
endif()
