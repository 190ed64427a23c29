scanimate_add_test(tracking_tests SOURCES skeleton_test.cc template_body_test.cc bvh_test.cc
  motion_clip_test.cc
  DEPS scanimate::tracking scanimate::retarget Ceres::ceres)
