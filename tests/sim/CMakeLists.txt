scanimate_add_test(sim_tests SOURCES shapes_test.cc rig_test.cc calibration_board_test.cc
  DEPS scanimate::sim opencv_imgproc opencv_calib3d opencv_aruco)
# Needs an EGL display (Mesa's surfaceless platform); skips without one.
scanimate_add_test(render_tests SOURCES render_test.cc
  DEPS scanimate::sim opencv_imgproc opencv_calib3d LABELS gl)
