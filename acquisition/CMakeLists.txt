# Camera backends: one CameraSource interface, a backend per URI scheme
# (sim:// lives in sim/, target sim_camera, registered by the program);
# silhouette extraction; the acquire daemon and the recorder.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)

scanimate_add_library(acquisition
  SOURCES src/camera.cc src/negotiation.cc src/hardware_camera.cc src/aravis_camera.cc
          src/v4l2_camera.cc src/libcamera_camera.cc src/replay_camera.cc src/silhouette.cc
          src/acquire_config.cc src/acquire.cc src/recorder.cc
  PUBLIC_DEPS scanimate::core scanimate::net opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_video PkgConfig::ARAVIS
               PkgConfig::LIBCAMERA yaml-cpp nlohmann_json::nlohmann_json)
