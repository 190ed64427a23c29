# The vocabulary every library shares: meshes and their files, the camera
# model and calibration, session folders, errors and progress. No networking
# here (that is net/), so pure-geometry libraries link no ZeroMQ.
scanimate_add_library(core
  SOURCES src/mesh.cc src/mesh_io.cc src/obj_io.cc src/ply_io.cc src/text_tokens.cc src/mesh_check.cc src/pc2.cc src/progress.cc src/file_util.cc src/output_location.cc
    src/staging_folder.cc src/session.cc src/camera.cc src/calibration_file.cc src/config.cc
  PUBLIC_DEPS Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgcodecs yaml-cpp spdlog::spdlog)
