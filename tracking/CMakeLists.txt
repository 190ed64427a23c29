scanimate_add_library(tracking
  SOURCES src/skeleton.cc src/template_body.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
