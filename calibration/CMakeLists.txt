# Studio calibration (docs/calibration.md): other tools' calibration files,
# board detection, intrinsics, extrinsics and bundle adjustment. Its own
# folder because it needs OpenCV's calib3d and aruco and Ceres, which sync/
# (frame sets and clocks, linked by the tracker daemon) should not carry.
scanimate_add_library(calibration
  SOURCES src/formats.cc src/toml_reader.cc src/xml_reader.cc src/board.cc src/intrinsics.cc
    src/rig.cc src/report.cc src/pnp.cc src/check.cc src/live.cc
  PUBLIC_DEPS scanimate::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_calib3d opencv_aruco Ceres::ceres
    nlohmann_json::nlohmann_json spdlog::spdlog)
