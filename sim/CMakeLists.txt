scanimate_add_library(sim
  SOURCES src/shapes.cc src/markers.cc src/faults.cc
  PUBLIC_DEPS scanimate::core scanimate::tracking Eigen3::Eigen)
