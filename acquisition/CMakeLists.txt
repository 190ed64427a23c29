# Camera backends: one CameraSource interface, a backend per URI scheme.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)

scanimate_add_library(acquisition
  SOURCES src/camera.cc src/negotiation.cc src/aravis_camera.cc src/v4l2_camera.cc
          src/libcamera_camera.cc src/replay_camera.cc src/sim_camera.cc
  PUBLIC_DEPS scanimate::core opencv_core
  PRIVATE_DEPS scanimate::sim opencv_imgproc opencv_imgcodecs PkgConfig::ARAVIS PkgConfig::LIBCAMERA)
