#pragma once
// Calibrating a recorded session (`scanimate calibrate SESSION`) and what it
// reports: per camera its intrinsics fit, coverage PNG and a verdict; per
// view its reprojection error; outlier views by name; the rig seen from
// above as a PNG.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scanimate/calibration/board.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/calibration/rig.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/session.h"

namespace scanimate::calibration {

struct SessionCalibrationOptions {
  DetectionOptions detection = SessionDetection();
  IntrinsicsOptions intrinsics;
  RigOptions rig;
  int frame_step = 1;           // every n-th frame of the session
  std::int64_t max_frames = 0;  // 0: all
  // Intrinsics fitted on at most this many views per camera, those that
  // cover its image best (ChooseIntrinsicViews); the bundle adjustment uses
  // every view.
  int max_intrinsic_views = 40;
  bool IsValid(std::string* why) const;
};

struct SessionCalibration {
  std::vector<std::string> names;
  std::vector<std::vector<BoardView>> views;            // per camera, every frame looked at
  std::vector<std::vector<BoardView>> intrinsic_views;  // per camera, those the intrinsics saw
  std::vector<IntrinsicsResult> intrinsics;             // per camera
  RigResult rig;
};

// Per camera, the board detected in each of its frames looked at
// (options.frame_step, max_frames; one progress step per frame).
std::vector<std::vector<BoardView>> DetectSessionBoards(const SessionReader& reader,
                                                        const BoardSpec& board,
                                                        const SessionCalibrationOptions& options,
                                                        Progress* progress = nullptr);

// Detects the board in every camera's frames, fits each camera's
// intrinsics, then the rig. Throws InputError naming the camera or frame.
SessionCalibration CalibrateSession(const std::filesystem::path& session, const BoardSpec& board,
                                    const SessionCalibrationOptions& options,
                                    Progress* progress = nullptr);

// report.txt (readable), report.json (the figures), coverage_<camera>.png,
// layout.png, in `folder` (created).
void WriteReport(const std::filesystem::path& folder, const SessionCalibration& calibration);

// The rig from above (x right, z down the page), cameras as arrows, the
// board's positions as dots.
void WriteLayoutPng(const std::filesystem::path& file, const RigResult& rig);

// The lines of report.txt.
std::vector<std::string> ReportLines(const SessionCalibration& calibration);

}  // namespace scanimate::calibration
