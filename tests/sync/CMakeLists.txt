scanimate_add_test(sync_tests SOURCES clock_model_test.cc frame_sets_test.cc
  DEPS scanimate::sync scanimate::sim)
