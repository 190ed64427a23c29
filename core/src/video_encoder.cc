#include "video_encoder.h"

#include <cassert>
#include <cstring>
#include <new>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <libavutil/dict.h>
#include <libavutil/log.h>
}

#include "scanimate/core/error.h"

namespace scanimate::internal {
namespace fs = std::filesystem;

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

bool HasEncoder(const std::string& name) {
  return avcodec_find_encoder_by_name(name.c_str()) != nullptr;
}

void VideoEncoder::Check(int code, const char* what) const {
  if (code < 0) throw std::runtime_error(file_.string() + ": " + what + ": " + AvError(code));
}

VideoEncoder::VideoEncoder(const fs::path& file, const VideoStreamSettings& settings)
    : file_(file) {
  // Encoders chat at AV_LOG_INFO (libx264 prints its settings and statistics
  // to stderr); the process's FFmpeg logging stays at warnings and errors.
  if (av_log_get_level() > AV_LOG_WARNING) av_log_set_level(AV_LOG_WARNING);
  // The destructor does not run when the constructor throws: free as we go.
  try {
    Check(
        avformat_alloc_output_context2(&format_, nullptr, settings.container.c_str(), file.c_str()),
        settings.container.c_str());
    const AVCodec* encoder = avcodec_find_encoder_by_name(settings.encoder.c_str());
    if (!encoder)
      throw std::runtime_error(file.string() + ": this FFmpeg has no " + settings.encoder +
                               " encoder");
    stream_ = avformat_new_stream(format_, nullptr);
    codec_ = avcodec_alloc_context3(encoder);
    frame_ = av_frame_alloc();
    packet_ = av_packet_alloc();
    if (!stream_ || !codec_ || !frame_ || !packet_) throw std::bad_alloc();
    codec_->width = settings.width;
    codec_->height = settings.height;
    codec_->pix_fmt = settings.pixel_format;
    codec_->time_base = settings.time_base;
    codec_->framerate = av_inv_q(settings.time_base);
    if (settings.pixel_format == AV_PIX_FMT_YUV420P) {
      // What cv::cvtColor's COLOR_BGR2YUV_I420 writes.
      codec_->color_range = AVCOL_RANGE_MPEG;
      codec_->colorspace = AVCOL_SPC_SMPTE170M;
    }
    if (format_->oformat->flags & AVFMT_GLOBALHEADER) codec_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    AVDictionary* options = nullptr;
    for (const auto& [key, value] : settings.encoder_options)
      av_dict_set(&options, key.c_str(), value.c_str(), 0);
    const int opened = avcodec_open2(codec_, encoder, &options);
    const AVDictionaryEntry* unknown = av_dict_get(options, "", nullptr, AV_DICT_IGNORE_SUFFIX);
    const std::string unknown_key = unknown ? unknown->key : "";
    av_dict_free(&options);
    Check(opened, ("opening the " + settings.encoder + " encoder").c_str());
    if (!unknown_key.empty())
      throw std::logic_error(settings.encoder + " encoder: no option '" + unknown_key + "'");
    Check(avcodec_parameters_from_context(stream_->codecpar, codec_), "stream parameters");
    stream_->time_base = codec_->time_base;
    stream_->avg_frame_rate = codec_->framerate;
    const int created = avio_open(&format_->pb, file.c_str(), AVIO_FLAG_WRITE);
    if (created < 0) throw InputError(file.string() + ": cannot create: " + AvError(created));
    Check(avformat_write_header(format_, nullptr), "writing the header");

    frame_->format = codec_->pix_fmt;
    frame_->width = settings.width;
    frame_->height = settings.height;
    Check(av_frame_get_buffer(frame_, 0), "allocating a frame");
  } catch (...) {
    Release();
    throw;
  }
}

VideoEncoder::~VideoEncoder() { Release(); }

void VideoEncoder::Release() {
  if (format_ && format_->pb) avio_closep(&format_->pb);
  avformat_free_context(format_);
  format_ = nullptr;
  avcodec_free_context(&codec_);
  av_frame_free(&frame_);
  av_packet_free(&packet_);
}

AVFrame* VideoEncoder::NextFrame() {
  Check(av_frame_make_writable(frame_), "frame buffer");
  return frame_;
}

void VideoEncoder::Send(std::int64_t pts) {
  frame_->pts = pts;
  Encode(frame_);
}

void VideoEncoder::Finish() {
  Encode(nullptr);
  Check(av_write_trailer(format_), "writing the trailer");
  Check(avio_closep(&format_->pb), "closing");
}

std::string VideoEncoder::codec_name() const { return codec_->codec->name; }

// Sends `frame` (nullptr: flush) and writes every packet it gives back.
void VideoEncoder::Encode(AVFrame* frame) {
  Check(avcodec_send_frame(codec_, frame), "encoding");
  for (;;) {
    const int got = avcodec_receive_packet(codec_, packet_);
    if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return;
    Check(got, "encoding");
    av_packet_rescale_ts(packet_, codec_->time_base, stream_->time_base);
    packet_->stream_index = stream_->index;
    Check(av_interleaved_write_frame(format_, packet_), "writing");
  }
}

void CopyBgrTo0Rgb32(const cv::Mat& bgr, AVFrame* frame) {
  assert(bgr.type() == CV_8UC3 && bgr.cols == frame->width && bgr.rows == frame->height);
  for (int y = 0; y < bgr.rows; ++y) {
    std::uint8_t* out = frame->data[0] + static_cast<std::ptrdiff_t>(y) * frame->linesize[0];
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      out[4 * x + 0] = in[3 * x + 0];
      out[4 * x + 1] = in[3 * x + 1];
      out[4 * x + 2] = in[3 * x + 2];
      out[4 * x + 3] = 0;
    }
  }
}

void CopyGrey(const cv::Mat& grey, AVFrame* frame) {
  assert(grey.type() == CV_8UC1 && grey.cols == frame->width && grey.rows == frame->height);
  for (int y = 0; y < grey.rows; ++y)
    std::memcpy(frame->data[0] + static_cast<std::ptrdiff_t>(y) * frame->linesize[0],
                grey.ptr<std::uint8_t>(y), static_cast<std::size_t>(grey.cols));
}

void CopyBgrToYuv420p(const cv::Mat& bgr, AVFrame* frame) {
  assert(bgr.type() == CV_8UC3 && bgr.cols == frame->width && bgr.rows == frame->height);
  assert(bgr.cols % 2 == 0 && bgr.rows % 2 == 0);
  // I420: the Y plane (rows x cols), then U and V (rows/2 x cols/2 each),
  // one after the other in a (3 rows / 2) x cols single-channel image.
  cv::Mat i420;
  cv::cvtColor(bgr, i420, cv::COLOR_BGR2YUV_I420);
  const std::uint8_t* in = i420.ptr<std::uint8_t>(0);
  const int widths[3] = {bgr.cols, bgr.cols / 2, bgr.cols / 2};
  const int heights[3] = {bgr.rows, bgr.rows / 2, bgr.rows / 2};
  for (int plane = 0; plane < 3; ++plane) {
    for (int y = 0; y < heights[plane]; ++y) {
      std::memcpy(frame->data[plane] + static_cast<std::ptrdiff_t>(y) * frame->linesize[plane], in,
                  static_cast<std::size_t>(widths[plane]));
      in += widths[plane];
    }
  }
}

}  // namespace scanimate::internal
