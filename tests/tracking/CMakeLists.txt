scanimate_add_test(tracking_tests SOURCES skeleton_test.cc DEPS scanimate::tracking Ceres::ceres)
