scanimate_add_library(sim
  SOURCES src/shapes.cc src/markers.cc src/rig.cc src/calibration_board.cc
          src/renderer.cc src/egl_context.cc src/gl_functions.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_aruco OpenGL::EGL)
