#pragma once
// What `scanimate session info|check|export` does with a recorded session
// (core/session.h, docs/sessions.md): sum it up, verify every frame, write a
// camera's frames out as PNG files.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/core/session.h"

namespace scanimate {

class Progress;

struct CameraSummary {
  std::string name;
  std::int64_t frames = 0;        // listed
  std::int64_t first_frame = -1;  // frame_index of the first and last listed (-1: none)
  std::int64_t last_frame = -1;
  // Frames of the session's rig range (the first to the last frame_index of
  // any camera) this camera does not list, and in how many runs.
  std::int64_t dropped = 0;
  std::int64_t gaps = 0;
  std::uint64_t bytes = 0;  // its folder on disk
};

struct SessionSummary {
  std::vector<CameraSummary> cameras;
  std::int64_t first_frame = -1;  // the rig range over all cameras
  std::int64_t last_frame = -1;
  std::uint64_t bytes = 0;  // the whole session folder on disk
};
SessionSummary SummarizeSession(const SessionReader& session);

// Reads and decodes every listed frame (and mask) of every camera. Returns
// one line per damaged frame, each naming the file, the camera and the
// frame (the reader's InputError), at most `max_errors` (the rest counted
// in *more_errors).
std::vector<std::string> CheckSessionFrames(const SessionReader& session, Progress* progress,
                                            std::size_t max_errors, std::int64_t* more_errors);

// Writes every listed frame of `camera` as `folder`/<frame_index>.png (the
// stored pixels exactly: BGR, grey, or the raw Bayer mosaic as grey), and
// its silhouettes as `folder`/masks/<frame_index>.png when the session has
// them. Creates `folder`. Returns the number of frames written.
std::int64_t ExportFramesAsPng(const SessionReader& session, int camera,
                               const std::filesystem::path& folder, Progress* progress);

// Writes every listed frame of `camera` as lossless FFV1 video in Matroska
// (`file`, FILE.mkv): BGR as is, grey and the Bayer mosaic as grey; each
// frame at its rig frame's time, so drops are gaps. Needs FFmpeg's libraries
// at build time (VideoExportAvailable). Returns the number of frames.
bool VideoExportAvailable();
std::int64_t ExportFramesAsVideo(const SessionReader& session, int camera,
                                 const std::filesystem::path& file, Progress* progress);

}  // namespace scanimate
