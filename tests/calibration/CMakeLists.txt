scanimate_add_test(calibration_tests SOURCES formats_test.cc board_test.cc rig_test.cc
  DEPS scanimate::calibration scanimate::sim opencv_imgproc opencv_calib3d)
# Simulator footage calibrated end to end: needs an EGL display (skips without one).
scanimate_add_test(calibration_footage_tests SOURCES footage_test.cc
  DEPS scanimate::calibration scanimate::sim LABELS gl)
