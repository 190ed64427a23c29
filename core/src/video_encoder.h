#pragma once
// FFmpeg's encoding plumbing in one place, for VideoWriter
// (core/video_writer.h) and the session's FFV1 export (session_video.cc):
// one output file holding one video stream. Built only with FFmpeg's
// libraries (core/CMakeLists.txt).
//
//   VideoEncoder encoder(file, settings);
//   for (each picture) { AVFrame* f = encoder.NextFrame(); fill f; encoder.Send(pts); }
//   encoder.Finish();
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

namespace scanimate::internal {

struct VideoStreamSettings {
  std::string container;                         // libavformat's muxer: "matroska", "mp4"
  std::string encoder;                           // libavcodec's encoder: "ffv1", "libx264", "mpeg4"
  AVPixelFormat pixel_format = AV_PIX_FMT_NONE;  // of the frames NextFrame hands out
  int width = 0;                                 // pixels
  int height = 0;                                //
  AVRational time_base{1, 25};  // of the pts given to Send; also the nominal frame period
  // AVOptions of the encoder (generic or its own) set when it opens, e.g.
  // {"preset", "veryfast"}; one it does not know is a bug (std::logic_error).
  std::vector<std::pair<std::string, std::string>> encoder_options;
};

// av_strerror's text of an FFmpeg error code.
std::string AvError(int code);

// True when this FFmpeg has an encoder of that name.
bool HasEncoder(const std::string& name);

class VideoEncoder {
 public:
  // Creates `file` and writes the container's header. Throws InputError
  // naming the file when it cannot be created, std::runtime_error naming it
  // when FFmpeg lacks the muxer or encoder or refuses the settings. Lowers
  // FFmpeg's (process-wide) log level to warnings.
  VideoEncoder(const std::filesystem::path& file, const VideoStreamSettings& settings);
  // Frees everything; a file not finished lacks its trailer.
  ~VideoEncoder();
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  // The picture to fill before Send: the settings' size and pixel format,
  // writable (the encoder may still hold the previous one).
  AVFrame* NextFrame();
  // Encodes NextFrame()'s picture at `pts` (time_base units, increasing)
  // and writes every packet the encoder gives back.
  void Send(std::int64_t pts);
  // Flushes the encoder and writes the trailer (once).
  void Finish();

  std::string codec_name() const;

 private:
  void Encode(AVFrame* frame);
  void Check(int code, const char* what) const;
  void Release();  // frees what the FFmpeg pointers hold

  std::filesystem::path file_;
  AVFormatContext* format_ = nullptr;
  AVCodecContext* codec_ = nullptr;
  AVStream* stream_ = nullptr;
  AVFrame* frame_ = nullptr;
  AVPacket* packet_ = nullptr;
};

// Pixel copies into a picture of NextFrame() (the same size as the image):
// BGR (CV_8UC3) as B,G,R,0 bytes (AV_PIX_FMT_0RGB32 on little-endian), grey
// (CV_8UC1) as AV_PIX_FMT_GRAY8, and BGR as yuv420p (AV_PIX_FMT_YUV420P, BT.601
// limited range, through cv::cvtColor; even sizes only).
void CopyBgrTo0Rgb32(const cv::Mat& bgr, AVFrame* frame);
void CopyGrey(const cv::Mat& grey, AVFrame* frame);
void CopyBgrToYuv420p(const cv::Mat& bgr, AVFrame* frame);

}  // namespace scanimate::internal
