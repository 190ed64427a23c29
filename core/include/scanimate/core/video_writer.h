#pragma once
// Video files of BGR pictures (previews, reports) through FFmpeg's libraries
// (libavcodec, libavformat), chosen by the file's extension:
//
//   .mp4  H.264 by libx264 when this FFmpeg has it (Debian's does), else
//         FFmpeg's own MPEG-4 part 2 encoder "mpeg4"; yuv420p (BT.601,
//         limited range), so a width or height that is odd is padded to even
//         by repeating the last column or row.
//   .mkv  FFV1 in Matroska: lossless, the BGR pixels exactly, any size.
//
//   VideoWriter video("preview.mp4", 1280, 480, 25.0);
//   for (each picture) video.Write(bgr);
//   video.Close();  // throws when the file cannot be finished
//
// A build without FFmpeg's libraries has no video: VideoWriterAvailable() is
// false and the constructor throws std::runtime_error saying so.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace scanimate {

// False when this build has no FFmpeg (the writer cannot be constructed).
bool VideoWriterAvailable();

class VideoWriter {
 public:
  // Creates `path` for pictures of width x height (> 0) at `fps` (> 0)
  // frames per second. `encoder`: empty for the extension's choice above, or
  // one that fits the extension ("libx264" or "mpeg4" for .mp4, "ffv1" for
  // .mkv). Throws InputError naming the file when its extension is neither
  // or it cannot be created, std::invalid_argument on a bad size, fps or
  // encoder, std::runtime_error when there is no FFmpeg, FFmpeg lacks the
  // encoder or refuses.
  VideoWriter(const std::filesystem::path& path, int width, int height, double fps,
              const std::string& encoder = "");
  // Closes the file when Close was not called, without throwing (a failure
  // is logged).
  ~VideoWriter();
  VideoWriter(VideoWriter&&) noexcept;
  VideoWriter& operator=(VideoWriter&&) noexcept;
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One picture: CV_8UC3 BGR of the writer's width x height, shown for one
  // frame period. Throws std::invalid_argument on another type or size,
  // std::logic_error after Close, std::runtime_error when encoding fails.
  void Write(const cv::Mat& bgr);
  // Flushes the encoder and writes the container's trailer; throws
  // std::runtime_error naming the file when that fails. Once closed, further
  // calls do nothing.
  void Close();

  const std::filesystem::path& path() const;
  std::string codec_name() const;  // the encoder: "libx264", "mpeg4", "ffv1"
  std::int64_t frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate
