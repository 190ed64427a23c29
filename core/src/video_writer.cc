// VideoWriter through FFmpeg (video_encoder.h holds the plumbing).
#include "scanimate/core/video_writer.h"

#include <cmath>
#include <optional>
#include <stdexcept>

#include <spdlog/spdlog.h>
#include <opencv2/core.hpp>

#include "scanimate/core/error.h"
#include "video_encoder.h"

namespace scanimate {
namespace fs = std::filesystem;

bool VideoWriterAvailable() { return true; }

struct VideoWriter::Impl {
  fs::path path;
  int width = 0;  // of the pictures Write takes
  int height = 0;
  bool lossless = false;  // .mkv: BGR0 FFV1; else yuv420p, padded to even
  std::optional<internal::VideoEncoder> encoder;
  std::string codec;
  std::int64_t frames = 0;
  bool closed = false;
  cv::Mat padded;  // reused
};

VideoWriter::VideoWriter(const fs::path& path, int width, int height, double fps,
                         const std::string& encoder)
    : impl_(std::make_unique<Impl>()) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("VideoWriter: bad size " + std::to_string(width) + "x" +
                                std::to_string(height));
  if (!(fps > 0) || !std::isfinite(fps))
    throw std::invalid_argument("VideoWriter: bad fps " + std::to_string(fps));
  const fs::path extension = path.extension();
  internal::VideoStreamSettings settings;
  if (extension == ".mkv") {
    if (!encoder.empty() && encoder != "ffv1")
      throw std::invalid_argument("VideoWriter: " + path.string() + ": .mkv takes ffv1, not " +
                                  encoder);
    impl_->lossless = true;
    settings.container = "matroska";
    settings.encoder = "ffv1";
    settings.pixel_format = AV_PIX_FMT_0RGB32;
    settings.encoder_options = {{"level", "3"}};
  } else if (extension == ".mp4") {
    if (!encoder.empty() && encoder != "libx264" && encoder != "mpeg4")
      throw std::invalid_argument("VideoWriter: " + path.string() +
                                  ": .mp4 takes libx264 or mpeg4, not " + encoder);
    settings.container = "mp4";
    settings.encoder = !encoder.empty()                  ? encoder
                       : internal::HasEncoder("libx264") ? "libx264"
                                                         : "mpeg4";
    settings.pixel_format = AV_PIX_FMT_YUV420P;
    if (settings.encoder == "libx264")
      settings.encoder_options = {{"preset", "veryfast"}, {"crf", "20"}};
    else  // a fixed quantiser of 3 (2 is best, 31 worst)
      settings.encoder_options = {{"flags", "+qscale"},
                                  {"global_quality", std::to_string(3 * FF_QP2LAMBDA)}};
  } else {
    throw InputError(path.string() + ": cannot write a video of that kind (.mp4 or .mkv)");
  }
  impl_->path = path;
  impl_->width = width;
  impl_->height = height;
  settings.width = impl_->lossless ? width : width + width % 2;
  settings.height = impl_->lossless ? height : height + height % 2;
  // MPEG-4 part 2 allows time-base denominators up to 65535.
  settings.time_base = av_d2q(1.0 / fps, 65535);
  impl_->encoder.emplace(path, settings);
  impl_->codec = impl_->encoder->codec_name();
}

VideoWriter::~VideoWriter() {
  if (!impl_ || impl_->closed) return;
  try {
    Close();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
  }
}

VideoWriter::VideoWriter(VideoWriter&&) noexcept = default;
VideoWriter& VideoWriter::operator=(VideoWriter&&) noexcept = default;

void VideoWriter::Write(const cv::Mat& bgr) {
  Impl& w = *impl_;
  if (w.closed) throw std::logic_error("VideoWriter: " + w.path.string() + ": already closed");
  if (bgr.type() != CV_8UC3 || bgr.cols != w.width || bgr.rows != w.height)
    throw std::invalid_argument(
        "VideoWriter: " + w.path.string() + ": expected a " + std::to_string(w.width) + "x" +
        std::to_string(w.height) + " BGR picture, got " + std::to_string(bgr.cols) + "x" +
        std::to_string(bgr.rows) + " with " + std::to_string(bgr.channels()) + " channel(s)");
  AVFrame* picture = w.encoder->NextFrame();
  if (w.lossless) {
    internal::CopyBgrTo0Rgb32(bgr, picture);
  } else if (bgr.cols % 2 == 0 && bgr.rows % 2 == 0) {
    internal::CopyBgrToYuv420p(bgr, picture);
  } else {
    cv::copyMakeBorder(bgr, w.padded, 0, bgr.rows % 2, 0, bgr.cols % 2, cv::BORDER_REPLICATE);
    internal::CopyBgrToYuv420p(w.padded, picture);
  }
  w.encoder->Send(w.frames);
  ++w.frames;
}

void VideoWriter::Close() {
  Impl& w = *impl_;
  if (w.closed) return;
  w.closed = true;  // a failed close is not retried
  w.encoder->Finish();
  w.encoder.reset();
}

const fs::path& VideoWriter::path() const { return impl_->path; }
std::string VideoWriter::codec_name() const { return impl_->codec; }
std::int64_t VideoWriter::frames_written() const { return impl_->frames; }

}  // namespace scanimate
