#pragma once
// The recorder: live cameras (the cameras of an acquire.yaml) into a session
// (core/session.h): frames, silhouettes, timestamps. Every completed frame
// survives a crash (the session writer's guarantee). Before it starts it
// measures the disk and refuses a rig the disk cannot keep up with.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/acquisition/acquire.h"

namespace scanimate::acquisition {

struct RecordOptions {
  std::filesystem::path output_folder;  // the session to create (must not exist, or be empty)
  std::int64_t frames = 0;              // per camera; 0: until stopped
  double duration_s = 0;                // 0: until stopped or `frames`
  bool write_masks = true;              // a silhouette per frame (from the config's plates)
  std::filesystem::path calibration;    // copied to calibration.yaml when given
  double assumed_fps = 25;              // rate for the disk check when the config sets none
  bool check_disk = true;               // measure the disk before recording
  bool IsValid(std::string* why) const;
};

struct DiskCheck {
  double measured_mb_s = 0;  // sustained write speed of the output's file system
  double required_mb_s = 0;  // what the rig produces: the stored size of each camera's
                             // first frame and silhouette (session format 2) x fps
  bool enough() const { return measured_mb_s >= 1.5 * required_mb_s; }
};

// Writes and syncs a `bytes` test file in `folder` and times it.
double MeasureDiskWriteSpeed(const std::filesystem::path& folder, std::size_t bytes = 64u << 20);

struct RecordSummary {
  std::int64_t frames = 0;  // written, all cameras
  std::uint64_t bytes = 0;
  double seconds = 0;
  double mb_per_s() const { return seconds > 0 ? bytes / 1e6 / seconds : 0; }
  DiskCheck disk;
  // One line per camera that failed on frames it then lost ("cam1: 2
  // frame(s) failed, the last: ..."); the recording went on without them.
  std::vector<std::string> camera_errors;
};

// Records until `stop`, `frames` or `duration_s`. Throws InputError, before
// anything is created, when the output folder is not empty, the calibration
// does not read (core/camera.h ReadCalibration) or lacks a camera, a camera
// cannot be opened, frames differ in size, or the disk is too slow (the
// message gives both figures).
RecordSummary Record(const AcquireConfig& config, const RecordOptions& options,
                     const std::atomic<bool>& stop);

}  // namespace scanimate::acquisition
