# Every dependency comes from Debian's packages (scripts/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Ceres REQUIRED)
# Camera model, calibration and session files (core), calibration boards (sim).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d aruco)
find_package(yaml-cpp REQUIRED)
# The headless studio renderer: EGL (surfaceless Mesa platform); GL entry
# points are loaded through eglGetProcAddress, so no libGL is linked.
find_package(OpenGL REQUIRED COMPONENTS EGL)

# SuiteSparse 5.12 ships no CMake package: find CHOLMOD by hand.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(scanimate_cholmod INTERFACE)
target_include_directories(scanimate_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(scanimate_cholmod INTERFACE ${CHOLMOD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})
add_library(scanimate::cholmod ALIAS scanimate_cholmod)

# Wire protocol (net/wire.h): FlatBuffers headers plus flatc to generate the
# schema's header at build time; ZeroMQ (libzmq with CURVE through libsodium,
# cppzmq's zmq.hpp) for sockets and their security.
find_package(FlatBuffers CONFIG REQUIRED)
if(TARGET flatbuffers::flatc)
  set(SCANIMATE_FLATC flatbuffers::flatc)
else()
  find_program(SCANIMATE_FLATC flatc REQUIRED)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZMQ REQUIRED IMPORTED_TARGET libzmq)
add_library(scanimate_zmq INTERFACE)
target_link_libraries(scanimate_zmq INTERFACE PkgConfig::LIBZMQ)
add_library(scanimate::zmq ALIAS scanimate_zmq)
