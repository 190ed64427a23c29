scanimate_add_test(tracking_tests SOURCES skeleton_test.cc template_body_test.cc bvh_test.cc
  motion_clip_test.cc performer_shape_test.cc
  DEPS scanimate::tracking scanimate::retarget Ceres::ceres)
# The tracker on rendered silhouettes: needs an EGL display (skips without one).
scanimate_add_test(tracker_tests SOURCES tracker_test.cc pose_solver_test.cc tracker_test_support.cc
  DEPS scanimate::tracking scanimate::sim Ceres::ceres opencv_imgproc LABELS gl)
target_include_directories(tracker_tests PRIVATE ${CMAKE_SOURCE_DIR}/tracking/src)
