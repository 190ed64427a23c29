// Built without FFmpeg's libraries: no video export (PNG export remains) and
// no VideoWriter.
#include <stdexcept>

#include "scanimate/core/error.h"
#include "scanimate/core/session_inspect.h"
#include "scanimate/core/video_writer.h"

namespace scanimate {

bool VideoExportAvailable() { return false; }

std::int64_t ExportFramesAsVideo(const SessionReader&, int, const std::filesystem::path& file,
                                 Progress*) {
  throw InputError(file.string() +
                   ": video export is not built (FFmpeg's libraries were not found); give a "
                   "folder for PNG files");
}

bool VideoWriterAvailable() { return false; }

struct VideoWriter::Impl {
  std::filesystem::path path;
};

VideoWriter::VideoWriter(const std::filesystem::path& path, int, int, double, const std::string&) {
  throw std::runtime_error(path.string() +
                           ": cannot write video: this build has no FFmpeg (libavcodec, "
                           "libavformat were not found when it was configured)");
}
VideoWriter::~VideoWriter() = default;
VideoWriter::VideoWriter(VideoWriter&&) noexcept = default;
VideoWriter& VideoWriter::operator=(VideoWriter&&) noexcept = default;
// Never reached: no VideoWriter is ever constructed.
void VideoWriter::Write(const cv::Mat&) {}
void VideoWriter::Close() {}
const std::filesystem::path& VideoWriter::path() const { return impl_->path; }
std::string VideoWriter::codec_name() const { return ""; }
std::int64_t VideoWriter::frames_written() const { return 0; }

}  // namespace scanimate
