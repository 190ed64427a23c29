// `scanimate session export --out FILE.mkv`: a camera's frames as lossless
// FFV1 video in Matroska, through FFmpeg's libraries (players open it). The
// FFmpeg plumbing is video_encoder.h's, shared with VideoWriter.
#include "scanimate/core/progress.h"
#include "scanimate/core/session_inspect.h"
#include "video_encoder.h"

namespace scanimate {
namespace fs = std::filesystem;

bool VideoExportAvailable() { return true; }

std::int64_t ExportFramesAsVideo(const SessionReader& session, int camera, const fs::path& file,
                                 Progress* progress) {
  const SessionInfo& info = session.info();
  const bool colour = info.pixel_format == PixelFormat::kBgr8;
  internal::VideoStreamSettings settings;
  settings.container = "matroska";
  settings.encoder = "ffv1";
  // BGR as B,G,R,0 bytes; grey and the raw Bayer mosaic as grey.
  settings.pixel_format = colour ? AV_PIX_FMT_0RGB32 : AV_PIX_FMT_GRAY8;
  settings.width = info.width;
  settings.height = info.height;
  // Rig frames are the clock: a dropped frame is a gap in the video's time.
  settings.time_base = av_d2q(1.0 / info.fps, 1000000);
  settings.encoder_options = {{"level", "3"}};
  internal::VideoEncoder encoder(file, settings);

  const std::vector<FrameStamp>& frames = session.frames(camera);
  std::int64_t written = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const cv::Mat image = session.ReadFrame(camera, k);
    AVFrame* picture = encoder.NextFrame();
    if (colour)
      internal::CopyBgrTo0Rgb32(image, picture);
    else
      internal::CopyGrey(image, picture);
    encoder.Send(frames[k].frame_index - frames.front().frame_index);
    ++written;
    if (progress) progress->Advance();
  }
  encoder.Finish();
  return written;
}

}  // namespace scanimate
