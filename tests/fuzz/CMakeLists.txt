# The libFuzzer targets, as their own small project configured with clang++
# (the main build is GCC's): tests/CMakeLists.txt adds it as an
# ExternalProject. It compiles the decoders' sources from net/ (and the file
# readers' from core/, retarget/ and acquisition/: calibration.yaml,
# session.yaml, correspondences, acquire.yaml; and the app's command line) with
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
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
find_package(FlatBuffers CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMAGE_CODECS REQUIRED IMPORTED_TARGET spng libturbojpeg)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -gline-tables-only)
# PNG and JPEG (core/image_codec.h), which the masks and the session frames use.
add_library(image_codec_fuzz_lib STATIC ${SCANIMATE_SOURCE_DIR}/core/src/image_codec.cc)
target_include_directories(image_codec_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/core/include)
target_link_libraries(image_codec_fuzz_lib PUBLIC opencv_core opencv_imgproc PRIVATE PkgConfig::IMAGE_CODECS)
target_compile_options(image_codec_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

add_library(wire_fuzz_lib STATIC
  ${SCANIMATE_SOURCE_DIR}/net/src/wire.cc
  ${SCANIMATE_SOURCE_DIR}/net/src/mask_codec.cc)
target_include_directories(wire_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/core/include ${SCANIMATE_SOURCE_DIR}/net/include
  PRIVATE ${SCANIMATE_WIRE_GENERATED_DIR})
target_link_libraries(wire_fuzz_lib PUBLIC Eigen3::Eigen opencv_core opencv_imgproc image_codec_fuzz_lib
  PRIVATE flatbuffers::flatbuffers)
target_compile_options(wire_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

# The file readers (calibration.yaml, session.yaml, correspondences JSON).
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_library(reader_fuzz_lib STATIC
  ${SCANIMATE_SOURCE_DIR}/core/src/camera.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/calibration_file.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/session.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/frame_store.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/config.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/file_util.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/mesh.cc
  ${SCANIMATE_SOURCE_DIR}/core/src/mesh_check.cc
  ${SCANIMATE_SOURCE_DIR}/retarget/src/correspondences.cc)
target_include_directories(reader_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/core/include
  ${SCANIMATE_SOURCE_DIR}/retarget/include PRIVATE ${SCANIMATE_SOURCE_DIR}/core/src)
target_link_libraries(reader_fuzz_lib PUBLIC Eigen3::Eigen opencv_core image_codec_fuzz_lib
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json spdlog::spdlog PkgConfig::ZSTD)
target_compile_options(reader_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

# acquire.yaml: its reader with what it calls (the camera URI's form, the
# settings' and silhouette options' checks, net's endpoint rules). The
# reader opens no camera, so the backends are left out (no_camera_backends.cc).
pkg_check_modules(LIBZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(OpenCV 4 REQUIRED COMPONENTS video)
add_library(acquire_config_fuzz_lib STATIC
  ${SCANIMATE_SOURCE_DIR}/acquisition/src/acquire_config.cc
  ${SCANIMATE_SOURCE_DIR}/acquisition/src/camera.cc
  ${SCANIMATE_SOURCE_DIR}/acquisition/src/negotiation.cc
  ${SCANIMATE_SOURCE_DIR}/acquisition/src/silhouette.cc
  ${SCANIMATE_SOURCE_DIR}/net/src/daemon_sockets.cc
  ${SCANIMATE_SOURCE_DIR}/net/src/secure_socket.cc
  no_camera_backends.cc)
target_include_directories(acquire_config_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/acquisition/include
  ${SCANIMATE_SOURCE_DIR}/net/include PRIVATE ${SCANIMATE_SOURCE_DIR}/acquisition/src)
target_link_libraries(acquire_config_fuzz_lib PUBLIC reader_fuzz_lib opencv_video PkgConfig::LIBZMQ)
target_compile_options(acquire_config_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

# The command line: the app's option registration (app/*_options.cc), which
# links no library code, over the libraries' headers (their options structs).
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
# The list is the app's own (SCANIMATE_APP_OPTION_SOURCES, app/CMakeLists.txt).
if(NOT SCANIMATE_APP_OPTION_SOURCES)
  message(FATAL_ERROR "SCANIMATE_APP_OPTION_SOURCES (the app's option sources) is needed")
endif()
add_library(command_line_fuzz_lib STATIC ${SCANIMATE_APP_OPTION_SOURCES})
target_include_directories(command_line_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/app)
foreach(library core net tracking retarget sim acquisition live)
  target_include_directories(command_line_fuzz_lib PUBLIC ${SCANIMATE_SOURCE_DIR}/${library}/include)
endforeach()
target_link_libraries(command_line_fuzz_lib PUBLIC CLI11::CLI11 fmt::fmt Eigen3::Eigen opencv_core)
target_compile_options(command_line_fuzz_lib PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)

set(wire_targets silhouette pose scan mask_rle)
set(reader_targets calibration session correspondences)
foreach(target IN LISTS wire_targets reader_targets ITEMS acquire_config command_line)
  add_executable(fuzz_${target} fuzz_${target}.cc)
  if(target IN_LIST wire_targets)
    target_link_libraries(fuzz_${target} PRIVATE wire_fuzz_lib)
  elseif(target IN_LIST reader_targets)
    target_link_libraries(fuzz_${target} PRIVATE reader_fuzz_lib)
  else()
    target_link_libraries(fuzz_${target} PRIVATE ${target}_fuzz_lib)
  endif()
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer ${sanitizers})
endforeach()
