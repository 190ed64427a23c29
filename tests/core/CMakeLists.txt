scanimate_add_test(core_tests SOURCES mesh_io_test.cc mesh_check_test.cc output_location_test.cc pc2_test.cc session_test.cc camera_test.cc
  config_test.cc image_codec_test.cc checked_file_test.cc
  DEPS scanimate::core opencv_core opencv_calib3d opencv_imgproc spdlog::spdlog)
# VideoWriter and the session's video export (FFmpeg; skip without it), read
# back through OpenCV's video input.
scanimate_add_test(video_writer_tests SOURCES video_writer_test.cc
  DEPS scanimate::core opencv_core opencv_imgproc opencv_videoio)
