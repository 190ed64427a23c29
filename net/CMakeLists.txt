# The wire between hosts: messages and their FlatBuffers header schema
# (wire.h, mask codecs), ZeroMQ sockets carrying them (wire_socket.h) and
# CURVE security (secure_socket.h). Linked only by the daemons' side:
# acquisition (the acquire daemon) and app.

# The wire protocol's header schema, compiled by flatc into the build tree.
set(SCANIMATE_WIRE_SCHEMA ${CMAKE_CURRENT_SOURCE_DIR}/schema/messages.fbs)
set(SCANIMATE_WIRE_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(SCANIMATE_WIRE_GENERATED_DIR ${SCANIMATE_WIRE_GENERATED_DIR} PARENT_SCOPE)
add_custom_command(
  OUTPUT ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h
  COMMAND ${SCANIMATE_FLATC} --cpp --scoped-enums -o ${SCANIMATE_WIRE_GENERATED_DIR} ${SCANIMATE_WIRE_SCHEMA}
  DEPENDS ${SCANIMATE_WIRE_SCHEMA}
  COMMENT "flatc: net/schema/messages.fbs"
  VERBATIM)
add_custom_target(wire_schema DEPENDS ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h)

scanimate_add_library(net
  SOURCES src/wire.cc src/mask_codec.cc src/wire_socket.cc src/secure_socket.cc src/daemon_sockets.cc
    ${SCANIMATE_WIRE_GENERATED_DIR}/messages_generated.h
  PUBLIC_DEPS scanimate::core Eigen3::Eigen opencv_core scanimate::zmq
  PRIVATE_DEPS opencv_imgproc flatbuffers::flatbuffers)
target_include_directories(net PRIVATE ${SCANIMATE_WIRE_GENERATED_DIR})

# `scanimate status`: every daemon's control socket asked at once, one screen
# or one JSON document (docs/status.md).
scanimate_add_library(studio_status
  SOURCES src/studio_status.cc
  PUBLIC_DEPS scanimate::core scanimate::net scanimate::zmq
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  HEADERS include/scanimate/net/studio_status.h)
