scanimate_add_test(retarget_tests SOURCES correspondences_test.cc retargeter_test.cc reliability_test.cc constraints_test.cc DEPS scanimate::retarget scanimate::sim)
# Its own binary: it interposes malloc to count allocations.
scanimate_add_test(retarget_allocation_tests SOURCES allocation_test.cc
  DEPS scanimate::retarget scanimate::sim)
