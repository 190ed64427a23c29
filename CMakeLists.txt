cmake_minimum_required(VERSION 3.25)
project(scanimate VERSION 0.1.0 LANGUAGES C CXX)

# Release unless told otherwise: the retarget core is only meaningful optimised.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)

option(SCANIMATE_BUILD_TESTS "Build the ctest suite" ON)
option(SCANIMATE_BUILD_BENCH "Build the benchmarks" ON)
option(SCANIMATE_NATIVE "Optimise for this machine's CPU (-march=native)" OFF)
if(SCANIMATE_NATIVE)
  add_compile_options(-march=native)
endif()

# Where the project's shared real data lives (beside the checkout). Tests and
# benchmarks skip the cases that need it when it is absent.
set(SCANIMATE_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "shared real data")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_SOURCE_DIR}/cmake")
include(ScanimateHelpers)
include(ScanimateDependencies)

add_subdirectory(core)
add_subdirectory(net)
add_subdirectory(tracking)
add_subdirectory(sync)
add_subdirectory(sim)
add_subdirectory(acquisition)
add_subdirectory(retarget)
add_subdirectory(app)

if(SCANIMATE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SCANIMATE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
