// `scanimate session export --out FILE.mkv`: a camera's frames as lossless
// FFV1 video in Matroska, through FFmpeg's libraries (players open it).
#include <cstring>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
}

#include "scanimate/core/error.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/session_inspect.h"

namespace scanimate {
namespace fs = std::filesystem;
namespace {

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

// Owns what one export allocates.
struct Encoder {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  ~Encoder() {
    if (format && format->pb) avio_closep(&format->pb);
    avformat_free_context(format);
    avcodec_free_context(&codec);
    av_frame_free(&frame);
    av_packet_free(&packet);
  }
};

void Check(int code, const char* what) {
  if (code < 0)
    throw std::runtime_error(std::string("video export: ") + what + ": " + AvError(code));
}

// Sends `frame` (nullptr: flush) and writes every packet it gives back.
void Encode(Encoder& e, AVStream* stream, AVFrame* frame) {
  Check(avcodec_send_frame(e.codec, frame), "encoding");
  for (;;) {
    const int got = avcodec_receive_packet(e.codec, e.packet);
    if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return;
    Check(got, "encoding");
    av_packet_rescale_ts(e.packet, e.codec->time_base, stream->time_base);
    e.packet->stream_index = stream->index;
    Check(av_interleaved_write_frame(e.format, e.packet), "writing");
  }
}

}  // namespace

bool VideoExportAvailable() { return true; }

std::int64_t ExportFramesAsVideo(const SessionReader& session, int camera, const fs::path& file,
                                 Progress* progress) {
  const SessionInfo& info = session.info();
  Encoder e;
  Check(avformat_alloc_output_context2(&e.format, nullptr, "matroska", file.c_str()), "matroska");
  const AVCodec* ffv1 = avcodec_find_encoder(AV_CODEC_ID_FFV1);
  if (!ffv1) throw std::runtime_error("video export: this FFmpeg has no FFV1 encoder");
  AVStream* stream = avformat_new_stream(e.format, nullptr);
  e.codec = avcodec_alloc_context3(ffv1);
  e.frame = av_frame_alloc();
  e.packet = av_packet_alloc();
  if (!stream || !e.codec || !e.frame || !e.packet) throw std::bad_alloc();
  const bool colour = info.pixel_format == PixelFormat::kBgr8;
  e.codec->width = info.width;
  e.codec->height = info.height;
  // BGR as B,G,R,0 bytes (0RGB32 on little-endian); grey and the raw Bayer
  // mosaic as grey.
  e.codec->pix_fmt = colour ? AV_PIX_FMT_0RGB32 : AV_PIX_FMT_GRAY8;
  // Rig frames are the clock: a dropped frame is a gap in the video's time.
  e.codec->time_base = av_d2q(1.0 / info.fps, 1000000);
  e.codec->level = 3;
  if (e.format->oformat->flags & AVFMT_GLOBALHEADER) e.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  Check(avcodec_open2(e.codec, ffv1, nullptr), "opening the FFV1 encoder");
  Check(avcodec_parameters_from_context(stream->codecpar, e.codec), "stream parameters");
  stream->time_base = e.codec->time_base;
  const int opened = avio_open(&e.format->pb, file.c_str(), AVIO_FLAG_WRITE);
  if (opened < 0) throw InputError(file.string() + ": cannot create: " + AvError(opened));
  Check(avformat_write_header(e.format, nullptr), "writing the header");

  e.frame->format = e.codec->pix_fmt;
  e.frame->width = info.width;
  e.frame->height = info.height;
  Check(av_frame_get_buffer(e.frame, 0), "allocating a frame");
  const std::vector<FrameStamp>& frames = session.frames(camera);
  std::int64_t written = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const cv::Mat image = session.ReadFrame(camera, k);
    Check(av_frame_make_writable(e.frame), "frame buffer");
    for (int y = 0; y < info.height; ++y) {
      std::uint8_t* out = e.frame->data[0] + static_cast<std::ptrdiff_t>(y) * e.frame->linesize[0];
      const std::uint8_t* in = image.ptr<std::uint8_t>(y);
      if (colour) {
        for (int x = 0; x < info.width; ++x) {
          out[4 * x + 0] = in[3 * x + 0];
          out[4 * x + 1] = in[3 * x + 1];
          out[4 * x + 2] = in[3 * x + 2];
          out[4 * x + 3] = 0;
        }
      } else {
        std::memcpy(out, in, static_cast<std::size_t>(info.width));
      }
    }
    e.frame->pts = frames[k].frame_index - frames.front().frame_index;
    Encode(e, stream, e.frame);
    ++written;
    if (progress) progress->Advance();
  }
  Encode(e, stream, nullptr);
  Check(av_write_trailer(e.format), "writing the trailer");
  return written;
}

}  // namespace scanimate
