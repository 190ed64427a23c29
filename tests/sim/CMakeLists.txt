scanimate_add_test(sim_tests SOURCES shapes_test.cc faults_test.cc rig_test.cc calibration_board_test.cc
  performer_spec_test.cc
  DEPS scanimate::sim opencv_imgproc opencv_calib3d opencv_aruco)
scanimate_add_test(people_tests SOURCES people_test.cc DEPS scanimate::sim)
scanimate_add_test(sim_motion_tests SOURCES motion_test.cc DEPS scanimate::sim)
# Need an EGL display (Mesa's surfaceless platform); skip without one.
scanimate_add_test(render_tests SOURCES render_test.cc
  DEPS scanimate::sim opencv_imgproc opencv_calib3d LABELS gl)
scanimate_add_test(studio_tests SOURCES studio_test.cc
  DEPS scanimate::sim opencv_imgproc opencv_calib3d opencv_aruco LABELS gl)
# sim:// through the camera registry; needs an EGL display (skips without one).
scanimate_add_test(sim_camera_tests SOURCES sim_camera_test.cc
  DEPS scanimate::sim_camera scanimate::sim LABELS gl)
