#include "scanimate/core/session_inspect.h"

#include <algorithm>
#include <cstdio>

#include "file_util.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/progress.h"

namespace scanimate {
namespace fs = std::filesystem;
namespace {

std::uint64_t FolderBytes(const fs::path& folder) {
  std::uint64_t bytes = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec)) bytes += it->file_size(ec);
  }
  return bytes;
}

}  // namespace

SessionSummary SummarizeSession(const SessionReader& session) {
  SessionSummary summary;
  for (int c = 0; c < session.num_cameras(); ++c) {
    const std::vector<FrameStamp>& frames = session.frames(c);
    if (frames.empty()) continue;
    if (summary.first_frame < 0 || frames.front().frame_index < summary.first_frame)
      summary.first_frame = frames.front().frame_index;
    summary.last_frame = std::max(summary.last_frame, frames.back().frame_index);
  }
  for (int c = 0; c < session.num_cameras(); ++c) {
    const std::vector<FrameStamp>& frames = session.frames(c);
    CameraSummary camera;
    camera.name = session.info().cameras[c];
    camera.frames = static_cast<std::int64_t>(frames.size());
    camera.bytes = FolderBytes(session.folder() / camera.name);
    if (!frames.empty()) {
      camera.first_frame = frames.front().frame_index;
      camera.last_frame = frames.back().frame_index;
    }
    // Walk the rig range: every frame index this camera skips is a drop.
    std::int64_t expected = summary.first_frame;
    for (const FrameStamp& stamp : frames) {
      if (stamp.frame_index > expected) {
        camera.dropped += stamp.frame_index - expected;
        ++camera.gaps;
      }
      expected = stamp.frame_index + 1;
    }
    if (summary.last_frame >= expected && summary.last_frame >= 0) {
      camera.dropped += summary.last_frame + 1 - expected;
      ++camera.gaps;
    }
    summary.cameras.push_back(camera);
  }
  summary.bytes = FolderBytes(session.folder());
  return summary;
}

std::vector<std::string> CheckSessionFrames(const SessionReader& session, Progress* progress,
                                            std::size_t max_errors, std::int64_t* more_errors) {
  std::vector<std::string> errors;
  *more_errors = 0;
  auto report = [&](const std::string& error) {
    if (errors.size() < max_errors) {
      errors.push_back(error);
    } else {
      ++*more_errors;
    }
  };
  for (int c = 0; c < session.num_cameras(); ++c) {
    for (std::size_t k = 0; k < session.frames(c).size(); ++k) {
      try {
        session.ReadFrame(c, k);
      } catch (const InputError& e) {
        report(e.what());
      }
      if (session.info().has_masks) {
        try {
          session.ReadMask(c, k);
        } catch (const InputError& e) {
          report(e.what());
        }
      }
      if (progress) progress->Advance();
    }
  }
  return errors;
}

std::int64_t ExportFramesAsPng(const SessionReader& session, int camera, const fs::path& folder,
                               Progress* progress) {
  const bool masks = session.info().has_masks;
  std::error_code ec;
  fs::create_directories(masks ? folder / "masks" : folder, ec);
  if (ec) throw InputError(folder.string() + ": cannot create: " + ec.message());
  std::int64_t written = 0;
  auto write = [](const fs::path& path, const cv::Mat& image) {
    const std::vector<std::uint8_t> png = EncodePng(image);
    internal::WriteFileAtomically(
        path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()),
        internal::Durability::kProcessCrash);
  };
  for (std::size_t k = 0; k < session.frames(camera).size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.png",
                  static_cast<long long>(session.frames(camera)[k].frame_index));
    write(folder / name, session.ReadFrame(camera, k));
    if (masks) write(folder / "masks" / name, session.ReadMask(camera, k));
    ++written;
    if (progress) progress->Advance();
  }
  return written;
}

}  // namespace scanimate
