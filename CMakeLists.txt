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
# CI turns every warning into an error (scripts/test sets it).
option(SCANIMATE_WERROR "Treat compiler warnings as errors" OFF)
if(SCANIMATE_WERROR)
  add_compile_options(-Werror)
endif()
# Sanitizers for the asan and tsan presets (CMakePresets.json): a value for
# -fsanitize=, e.g. "address,undefined" or "thread". docs/testing.md says
# which tests run under which.
set(SCANIMATE_SANITIZE "" CACHE STRING "sanitizers (-fsanitize=...), empty for none")
if(SCANIMATE_SANITIZE)
  add_compile_options(-fsanitize=${SCANIMATE_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SCANIMATE_SANITIZE})
  # Instrumented code defeats GCC's flow analysis: it warns falsely about
  # uninitialised values inside libstdc++ (std::regex, std::function).
  add_compile_options(-Wno-maybe-uninitialized)
  if(SCANIMATE_SANITIZE MATCHES "undefined")
    # A report fails the test instead of scrolling past.
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()

# Where the project's shared real data lives (beside the checkout). Tests and
# benchmarks skip the cases that need it when it is absent.
set(SCANIMATE_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "shared real data")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_SOURCE_DIR}/cmake")
include(ScanimateHelpers)
include(ScanimateDependencies)
if(SCANIMATE_BUILD_TESTS)
  # Only the tests need GoogleTest.
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()

add_subdirectory(core)
add_subdirectory(net)
add_subdirectory(tracking)
add_subdirectory(sync)
add_subdirectory(calibration)
add_subdirectory(sim)
add_subdirectory(acquisition)
add_subdirectory(retarget)
add_subdirectory(correspond)
add_subdirectory(live)
# Before app/ and tests/: it gives the page's folder (SCANIMATE_WEB_DIST_DIR).
add_subdirectory(web)
add_subdirectory(app)
# Which library may link which: the table in docs/conventions.md.
scanimate_check_dependencies(TABLE ${CMAKE_SOURCE_DIR}/docs/conventions.md EXECUTABLE scanimate AS app)

if(SCANIMATE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# Units, their user and default configs (install rules; checked by ctest).
add_subdirectory(systemd)
# The Debian package of all that (cpack -G DEB; docs/packaging.md).
include(ScanimatePackaging)
if(SCANIMATE_BUILD_TESTS)
  add_subdirectory(tests/packaging)  # after systemd/: it checks the units packed
endif()
if(SCANIMATE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
