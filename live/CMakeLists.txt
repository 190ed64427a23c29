# The live studio on one machine (docs/live.md): `scanimate live` starts the
# real daemons as processes on a recorded session and records what comes out.
# live_preview: the preview video and contact sheet of a run (the session's
# camera image with the tracked template drawn over, beside the deformed
# scan rendered from the same camera).
scanimate_add_library(live_preview
  SOURCES src/preview.cc
  PUBLIC_DEPS scanimate::core opencv_core
  PRIVATE_DEPS scanimate::sim opencv_imgproc
  HEADERS include/scanimate/live/preview.h)
scanimate_add_library(live
  SOURCES src/live_run.cc src/live_configs.cc src/daemon_process.cc
  PUBLIC_DEPS scanimate::core
  PRIVATE_DEPS scanimate::live_preview scanimate::net scanimate::zmq scanimate::tracking
               scanimate::track_session scanimate::retarget scanimate::studio_status
               nlohmann_json::nlohmann_json spdlog::spdlog)
