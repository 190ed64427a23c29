# The tracker's command and daemon (`scanimate track`): the real program on a
# small simulated session, and the daemon on loopback ZeroMQ sockets.
# Rendering the session needs an EGL display (label gl).
scanimate_add_test(track_command_tests SOURCES track_command_test.cc
  DEPS scanimate::track_session scanimate::tracking scanimate::retarget scanimate::sim
  LABELS cli gl TIMEOUT 300)
target_compile_definitions(track_command_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(track_command_tests scanimate)

scanimate_add_test(track_daemon_tests SOURCES track_daemon_test.cc
  DEPS scanimate::track_daemon scanimate::sim nlohmann_json::nlohmann_json opencv_imgproc
  TIMEOUT 180)
target_compile_definitions(track_daemon_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
# The state file's reader (tracking/src/tracker_state_file.h).
target_include_directories(track_daemon_tests PRIVATE ${CMAKE_SOURCE_DIR}/tracking/src)
add_dependencies(track_daemon_tests scanimate)
