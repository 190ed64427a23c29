// scanimate session info|check|export: a recorded session summed up,
// verified frame by frame, or a camera's frames written out as PNG files
// (core/session_inspect.h). Its options: session_options.cc.
#include <algorithm>
#include <optional>
#include <string>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/session.h"
#include "scanimate/core/session_inspect.h"

namespace scanimate::app {
namespace fs = std::filesystem;
namespace {

int Info(const SessionReader& session) {
  const SessionInfo& info = session.info();
  const SessionSummary summary = SummarizeSession(session);
  std::int64_t frames = 0, dropped = 0;
  for (const CameraSummary& camera : summary.cameras) {
    frames += camera.frames;
    dropped += camera.dropped;
  }
  std::printf("session %s: format %d, %s, %zu cameras, %dx%d %s at %g fps%s%s\n",
              session.folder().string().c_str(), info.format_version, info.rig.c_str(),
              info.cameras.size(), info.width, info.height,
              std::string(PixelFormatName(info.pixel_format)).c_str(), info.fps,
              info.has_masks ? ", with silhouettes" : "", info.synthetic ? ", synthetic" : "");
  std::printf(
      "rig frames %lld..%lld; %lld frames listed, %lld dropped; %.1f MB (%.0f bytes per frame)\n",
      static_cast<long long>(summary.first_frame), static_cast<long long>(summary.last_frame),
      static_cast<long long>(frames), static_cast<long long>(dropped), summary.bytes / 1e6,
      frames > 0 ? static_cast<double>(summary.bytes) / frames : 0.0);
  std::printf("%-12s %8s %10s %10s %8s %6s %10s\n", "camera", "frames", "first", "last", "dropped",
              "gaps", "MB");
  for (const CameraSummary& camera : summary.cameras) {
    std::printf("%-12s %8lld %10lld %10lld %8lld %6lld %10.1f\n", camera.name.c_str(),
                static_cast<long long>(camera.frames), static_cast<long long>(camera.first_frame),
                static_cast<long long>(camera.last_frame), static_cast<long long>(camera.dropped),
                static_cast<long long>(camera.gaps), camera.bytes / 1e6);
  }
  for (const std::string& warning : session.warnings())
    std::printf("warning: %s\n", warning.c_str());
  return kExitOk;
}

int Check(const SessionReader& session, const SessionCommandOptions& o) {
  std::size_t total = 0;
  for (int c = 0; c < session.num_cameras(); ++c) total += session.frames(c).size();
  std::optional<Progress> progress;
  if (!o.quiet) progress.emplace("checked frames", total);
  std::int64_t more = 0;
  const std::vector<std::string> errors = CheckSessionFrames(
      session, progress ? &*progress : nullptr, static_cast<std::size_t>(o.max_errors), &more);
  if (progress) progress->Done();
  if (errors.empty()) {
    spdlog::info("session: {}: all {} frames of {} cameras read and verified",
                 session.folder().string(), total, session.num_cameras());
    return kExitOk;
  }
  // Every damaged frame on its own line, then the one error line.
  for (std::size_t i = 1; i < errors.size(); ++i) spdlog::warn("{}", errors[i]);
  if (more > 0) spdlog::warn("... and {} more damaged frame(s)", more);
  throw InputError(errors.front() + " (" + std::to_string(errors.size() + more) +
                   " damaged frame(s) in all)");
}

int CameraOf(const SessionReader& session, const std::string& text) {
  const int by_name = session.CameraIndex(text);
  if (by_name >= 0) return by_name;
  if (!text.empty() && text.size() < 6 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    const int index = std::stoi(text);
    if (index < session.num_cameras()) return index;
  }
  std::string names;
  for (const std::string& name : session.info().cameras)
    names += (names.empty() ? "" : ", ") + name;
  throw InputError("--camera: no camera '" + text + "' in " + session.folder().string() +
                   " (cameras: " + names + ", or 0.." + std::to_string(session.num_cameras() - 1) +
                   ")");
}

int Export(const SessionReader& session, const SessionCommandOptions& o) {
  const int camera = CameraOf(session, o.camera);
  std::error_code ec;
  if (o.out.extension() == ".mkv") {
    if (fs::exists(o.out, ec))
      throw InputError("--out: " + o.out.string() + ": already exists (not overwritten)");
    std::optional<Progress> progress;
    if (!o.quiet) progress.emplace("exported frames", session.frames(camera).size());
    std::int64_t written = 0;
    try {
      written = ExportFramesAsVideo(session, camera, o.out, progress ? &*progress : nullptr);
    } catch (...) {
      fs::remove(o.out, ec);  // no half-written video left behind
      throw;
    }
    if (progress) progress->Done();
    spdlog::info("session: {} frames of camera {} written to {} (FFV1, Matroska)", written,
                 session.info().cameras[camera], o.out.string());
    return kExitOk;
  }
  if (fs::exists(o.out, ec) && !fs::is_empty(o.out, ec))
    throw InputError("--out: " + o.out.string() + ": already exists and is not empty");
  std::optional<Progress> progress;
  if (!o.quiet) progress.emplace("exported frames", session.frames(camera).size());
  const std::int64_t written =
      ExportFramesAsPng(session, camera, o.out, progress ? &*progress : nullptr);
  if (progress) progress->Done();
  spdlog::info("session: {} frames of camera {} written to {}", written,
               session.info().cameras[camera], o.out.string());
  return kExitOk;
}

}  // namespace

int RunSession(const SessionCommandOptions& o) {
  // Validate first, create last.
  if (o.action == SessionAction::kExport) CheckOutputLocation(o.out, "--out");
  const SessionReader session(o.session);
  switch (o.action) {
    case SessionAction::kInfo:
      return Info(session);
    case SessionAction::kCheck:
      return Check(session, o);
    case SessionAction::kExport:
      return Export(session, o);
  }
  return kExitFailure;
}

}  // namespace scanimate::app
