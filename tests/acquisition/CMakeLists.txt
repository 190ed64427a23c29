scanimate_add_test(acquisition_tests SOURCES camera_test.cc negotiation_test.cc replay_test.cc
  DEPS scanimate::acquisition opencv_imgproc opencv_imgcodecs)
# A real GigE Vision peer: Aravis's fake camera on loopback (skips without it).
scanimate_add_test(aravis_tests SOURCES aravis_test.cc
  DEPS scanimate::acquisition LABELS aravis TIMEOUT 120)
# Need an EGL display (Mesa's surfaceless platform); skip without one.
scanimate_add_test(acquisition_sim_tests SOURCES sim_camera_test.cc
  DEPS scanimate::acquisition scanimate::sim LABELS gl)
# Renders small simulated sessions: needs an EGL display (skips without one).
scanimate_add_test(silhouette_tests SOURCES silhouette_test.cc
  DEPS scanimate::acquisition scanimate::sim opencv_imgproc LABELS gl)
