scanimate_add_test(acquisition_tests SOURCES camera_test.cc negotiation_test.cc replay_test.cc
  daemon_test.cc
  DEPS scanimate::acquisition opencv_imgproc)
# A real GigE Vision peer: Aravis's fake camera on loopback (skips without it).
# Only one fake camera can run at a time (GVCP port 3956): a resource lock.
scanimate_add_test(aravis_tests SOURCES aravis_test.cc
  DEPS scanimate::acquisition LABELS aravis TIMEOUT 180 RESOURCE_LOCK aravis_fake_camera)
# Renders small simulated sessions: needs an EGL display (skips without one).
scanimate_add_test(silhouette_tests SOURCES silhouette_test.cc
  DEPS scanimate::acquisition scanimate::sim opencv_imgproc LABELS gl)
# The acquire daemon and the recorder as processes of the real program, on
# loopback sockets, fed by a replayed simulated session.
scanimate_add_test(acquire_tests SOURCES acquire_test.cc
  DEPS scanimate::acquisition scanimate::sync scanimate::sim nlohmann_json::nlohmann_json
  LABELS gl TIMEOUT 180
  RESOURCE_LOCK aravis_fake_camera)
target_compile_definitions(acquire_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(acquire_tests scanimate)
