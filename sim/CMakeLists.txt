scanimate_add_library(sim
  SOURCES src/shapes.cc src/markers.cc src/faults.cc src/people.cc src/body_field.cc
          src/implicit_mesher.cc src/makehuman_person.cc src/bvh.cc src/motion.cc src/pose_fit.cc
          src/walk.cc
  PUBLIC_DEPS scanimate::core scanimate::tracking Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres nlohmann_json::nlohmann_json)
