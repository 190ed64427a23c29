scanimate_add_library(sim
  SOURCES src/shapes.cc src/markers.cc src/faults.cc src/performer_spec.cc src/people.cc
          src/body_field.cc src/implicit_mesher.cc src/makehuman_person.cc
          src/bvh_mapping.cc src/bvh_placement.cc src/bvh_import.cc src/resample.cc src/pose_fit.cc
          src/walk.cc src/rig.cc src/calibration_board.cc src/renderer.cc src/gl_helpers.cc
          src/studio_textures.cc src/projection.cc src/shadows.cc src/composition.cc src/egl_context.cc
          src/gl_functions.cc src/studio.cc
  PUBLIC_DEPS scanimate::core scanimate::tracking Eigen3::Eigen opencv_core
  PRIVATE_DEPS Ceres::ceres nlohmann_json::nlohmann_json opencv_imgproc opencv_aruco OpenGL::EGL)
# sim://, the live simulated studio as a camera backend: its own target so
# that acquisition need not link the renderer (scanimate/sim/sim_camera.h).
scanimate_add_library(sim_camera
  SOURCES src/sim_camera.cc
  PUBLIC_DEPS scanimate::acquisition
  PRIVATE_DEPS scanimate::sim opencv_imgproc)
