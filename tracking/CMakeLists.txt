scanimate_add_library(tracking
  SOURCES src/skeleton.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen)
