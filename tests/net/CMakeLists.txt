scanimate_add_test(net_tests SOURCES wire_test.cc
  DEPS scanimate::net opencv_core opencv_imgproc)
# CURVE on loopback sockets (tcp://127.0.0.1:*, bounded timeouts).
scanimate_add_test(net_socket_tests SOURCES secure_socket_test.cc
  DEPS scanimate::net opencv_core opencv_imgproc LABELS net TIMEOUT 60)
# `scanimate status`: fake daemons' ROUTER sockets on loopback, and the program.
scanimate_add_test(studio_status_tests SOURCES studio_status_test.cc
  DEPS scanimate::studio_status nlohmann_json::nlohmann_json LABELS net TIMEOUT 120)
target_compile_definitions(studio_status_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(studio_status_tests scanimate)
