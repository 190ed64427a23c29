scanimate_add_library(tracking
  SOURCES src/skeleton.cc src/template_body.cc src/bvh.cc src/motion_clip.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
