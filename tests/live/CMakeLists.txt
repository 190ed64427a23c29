# The live runner and its preview (live/).
# `scanimate live`: the real daemons as processes on a small simulated
# session (rendering it needs an EGL display: label gl). Not under the
# sanitizers: it times a chain of four processes.
scanimate_add_test(live_tests SOURCES live_test.cc
  DEPS scanimate::sim scanimate::tracking scanimate::core nlohmann_json::nlohmann_json
  LABELS cli gl live TIMEOUT 400)
target_compile_definitions(live_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(live_tests scanimate)
# The preview video and contact sheet on a small simulated session; needs an
# EGL display (skips without one) and FFmpeg for the video.
scanimate_add_test(live_preview_tests SOURCES preview_test.cc
  DEPS scanimate::live_preview scanimate::sim opencv_imgproc opencv_videoio
  LABELS gl TIMEOUT 300)
# The daemons' processes as the live runner starts them.
scanimate_add_test(live_daemon_process_tests SOURCES daemon_process_test.cc DEPS scanimate::live)
