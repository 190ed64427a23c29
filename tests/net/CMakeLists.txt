scanimate_add_test(net_tests SOURCES wire_test.cc
  DEPS scanimate::net opencv_core opencv_imgproc)
# CURVE on loopback sockets (tcp://127.0.0.1:*, bounded timeouts).
scanimate_add_test(net_socket_tests SOURCES secure_socket_test.cc
  DEPS scanimate::net opencv_core opencv_imgproc LABELS net TIMEOUT 60)
