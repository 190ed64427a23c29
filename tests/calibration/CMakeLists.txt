scanimate_add_test(calibration_tests SOURCES formats_test.cc board_test.cc rig_test.cc
  DEPS scanimate::calibration scanimate::sim opencv_imgproc opencv_calib3d)
# Simulator footage calibrated end to end: needs an EGL display (skips without one).
scanimate_add_test(calibration_footage_tests SOURCES footage_test.cc
  DEPS scanimate::calibration scanimate::sim LABELS gl)
# `scanimate calibrate live` against a real acquire daemon on loopback,
# replaying simulated board footage (needs an EGL display; skips without one).
scanimate_add_test(calibration_live_tests SOURCES live_test.cc
  DEPS scanimate::calibration scanimate::sim LABELS gl TIMEOUT 120)
target_compile_definitions(calibration_live_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(calibration_live_tests scanimate)
