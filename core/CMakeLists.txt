# The wire protocol's header schema, compiled by flatc into the build tree.
set(SCANIMATE_WIRE_SCHEMA ${CMAKE_CURRENT_SOURCE_DIR}/schema/messages.fbs)
set(SCANIMATE_WIRE_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(SCANIMATE_WIRE_GENERATED_DIR ${SCANIMATE_WIRE_GENERATED_DIR} PARENT_SCOPE)
add_custom_command(
  OUTPUT ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h
  COMMAND ${SCANIMATE_FLATC} --cpp --scoped-enums -o ${SCANIMATE_WIRE_GENERATED_DIR} ${SCANIMATE_WIRE_SCHEMA}
  DEPENDS ${SCANIMATE_WIRE_SCHEMA}
  COMMENT "flatc: core/schema/messages.fbs"
  VERBATIM)
add_custom_target(wire_schema DEPENDS ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h)

scanimate_add_library(core
  SOURCES src/mesh.cc src/mesh_io.cc src/mesh_check.cc src/pc2.cc src/progress.cc src/file_util.cc src/output_location.cc
    src/session.cc src/camera.cc src/config.cc
    src/wire.cc src/mask_codec.cc src/wire_socket.cc src/secure_socket.cc
    ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h
  PUBLIC_DEPS Eigen3::Eigen opencv_core scanimate::zmq
  PRIVATE_DEPS tinyobjloader::tinyobjloader opencv_imgcodecs opencv_imgproc yaml-cpp spdlog::spdlog
    flatbuffers::flatbuffers)
target_include_directories(core PRIVATE ${SCANIMATE_WIRE_GENERATED_DIR})
