scanimate_add_library(tracking
  SOURCES src/skeleton.cc src/template_body.cc src/bvh.cc src/motion_clip.cc
          src/performer_shape.cc src/silhouette_views.cc src/silhouette_energy.cc
          src/pose_solver.cc src/tracker.cc src/shape_fit.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen opencv_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json Ceres::ceres opencv_imgproc)
