scanimate_add_library(sync
  SOURCES src/clock_model.cc src/frame_sets.cc src/evaluation.cc
  PUBLIC_DEPS scanimate::core)
