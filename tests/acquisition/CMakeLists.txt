# Renders small simulated sessions: needs an EGL display (skips without one).
scanimate_add_test(silhouette_tests SOURCES silhouette_test.cc
  DEPS scanimate::acquisition scanimate::sim opencv_imgproc LABELS gl)
