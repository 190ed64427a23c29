scanimate_add_library(tracking
  SOURCES src/skeleton.cc src/template_body.cc src/bvh.cc src/motion_clip.cc
          src/performer_shape.cc src/silhouette_views.cc src/silhouette_energy.cc
          src/pose_solver.cc src/tracker.cc src/shape_fit.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen opencv_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json Ceres::ceres opencv_imgproc OpenMP::OpenMP_CXX)

# Offline tracking of a recorded session (`scanimate track SESSION`): sessions
# and the acquire daemon's silhouette extractor around the pure tracker.
scanimate_add_library(track_session
  SOURCES src/track_session.cc
  PUBLIC_DEPS scanimate::core scanimate::tracking
  PRIVATE_DEPS scanimate::acquisition
  HEADERS include/scanimate/tracking/track_session.h)

# The tracker daemon (`scanimate track --config track.yaml`): `sil` in over
# ZeroMQ, frame sets by sync, `pose` out, status on a control socket.
scanimate_add_library(track_daemon
  SOURCES src/track_daemon.cc src/tracker_state_file.cc
  PUBLIC_DEPS scanimate::core scanimate::net scanimate::sync scanimate::tracking
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  HEADERS include/scanimate/tracking/track_daemon.h)
