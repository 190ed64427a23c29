# The vocabulary every library shares: meshes and their files, the camera
# model and calibration, session folders, errors and progress. No networking
# here (that is net/), so pure-geometry libraries link no ZeroMQ.
# zstd codes the frames of session format 2 (src/frame_store.h) and
# checked files (core/checked_file.h).
# PNG (libspng) and JPEG (libjpeg-turbo) in src/image_codec.cc: not
# OpenCV's imgcodecs, whose GDAL costs every process 0.2 s at start
# (core/image_codec.h).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(IMAGE_CODECS REQUIRED IMPORTED_TARGET spng libturbojpeg)
scanimate_add_library(core
  SOURCES src/mesh.cc src/mesh_io.cc src/obj_io.cc src/ply_io.cc src/text_tokens.cc src/mesh_check.cc src/pc2.cc src/progress.cc src/file_util.cc src/output_location.cc
    src/staging_folder.cc src/session.cc src/session_inspect.cc src/frame_store.cc src/camera.cc
    src/calibration_file.cc src/config.cc src/image_codec.cc src/checked_file.cc
  PUBLIC_DEPS Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc yaml-cpp spdlog::spdlog PkgConfig::ZSTD PkgConfig::IMAGE_CODECS)

# `scanimate session export --out FILE.mkv` (FFV1 in Matroska) and
# VideoWriter (core/video_writer.h: MP4, MKV) when FFmpeg's libraries are
# there (scripts/setup installs them); PNG export always.
pkg_check_modules(FFMPEG IMPORTED_TARGET libavcodec libavformat libavutil)
if(FFMPEG_FOUND)
  target_sources(core PRIVATE src/session_video.cc src/video_writer.cc src/video_encoder.cc)
  target_link_libraries(core PRIVATE PkgConfig::FFMPEG opencv_imgproc)
else()
  target_sources(core PRIVATE src/session_video_none.cc)
endif()
