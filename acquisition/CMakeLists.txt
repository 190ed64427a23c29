scanimate_add_library(acquisition
  SOURCES src/silhouette.cc
  PUBLIC_DEPS scanimate::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_video)
