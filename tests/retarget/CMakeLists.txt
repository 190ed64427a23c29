scanimate_add_test(retarget_tests SOURCES correspondences_test.cc retargeter_test.cc DEPS scanimate::retarget scanimate::sim)
