# The live runner and its preview (live/).
# The preview video and contact sheet on a small simulated session; needs an
# EGL display (skips without one) and FFmpeg for the video.
scanimate_add_test(live_preview_tests SOURCES preview_test.cc
  DEPS scanimate::live_preview scanimate::sim opencv_imgproc opencv_imgcodecs opencv_videoio
  LABELS gl TIMEOUT 300)
