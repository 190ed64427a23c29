# The libFuzzer targets, as their own small project configured with clang++
# (the main build is GCC's): tests/CMakeLists.txt adds it as an
# ExternalProject. It compiles the decoders' sources from net/ with
# -fsanitize=fuzzer,address,undefined against the schema header the main
# build generated (SCANIMATE_WIRE_GENERATED_DIR).
cmake_minimum_required(VERSION 3.25)
project(scanimate_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

if(NOT SCANIMATE_SOURCE_DIR OR NOT SCANIMATE_WIRE_GENERATED_DIR)
  message(FATAL_ERROR "configure through the main build: SCANIMATE_SOURCE_DIR and SCANIMATE_WIRE_GENERATED_DIR are needed")
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang++ (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(FlatBuffers CONFIG REQUIRED)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
add_library(wire_fuzz_lib STATIC
  ${SCANIMATE_SOURCE_DIR}/net/src/wire.cc
  ${SCANIMATE_SOURCE_DIR}/net/src/mask_codec.cc)
target_include_directories(wire_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/core/include ${SCANIMATE_SOURCE_DIR}/net/include
  PRIVATE ${SCANIMATE_WIRE_GENERATED_DIR})
target_link_libraries(wire_fuzz_lib PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs
  PRIVATE flatbuffers::flatbuffers)
target_compile_options(wire_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

foreach(target silhouette pose scan mask_rle)
  add_executable(fuzz_${target} fuzz_${target}.cc)
  target_link_libraries(fuzz_${target} PRIVATE wire_fuzz_lib)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer ${sanitizers})
endforeach()
