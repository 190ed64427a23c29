scanimate_add_test(core_tests SOURCES mesh_io_test.cc mesh_check_test.cc output_location_test.cc pc2_test.cc session_test.cc camera_test.cc
  config_test.cc
  DEPS scanimate::core opencv_core opencv_calib3d opencv_imgproc spdlog::spdlog)
