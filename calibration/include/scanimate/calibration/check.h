#pragma once
// Whether a stored calibration still holds (`scanimate calibrate check` and
// the live mode): board views that several cameras took at the same instant,
// each camera's corners reprojected through the board's pose as every other
// camera sees it. A camera that was bumped no longer agrees with the others:
// its drift is the median of those errors (docs/calibration.md "Check").
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "scanimate/calibration/board.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/core/camera.h"

namespace scanimate::calibration {

struct CheckOptions {
  double moved_px = 2.0;  // a camera whose median drift is above this has moved
  int min_views = 3;      // views shared with another camera before a verdict
  bool IsValid(std::string* why) const;
};

struct CameraDrift {
  std::string camera;
  int views = 0;         // views compared with other cameras
  double median_px = 0;  // drift: the median over those views
  double p95_px = 0;
  bool moved = false;
  // "cam3: moved: 9.61 px median drift over 24 views (about 0.50 deg)",
  // "cam0: ok: ...", or "cam5: unknown: 1 view shared with another camera".
  std::string verdict;
};

class DriftCheck {
 public:
  // Throws InputError when the options or the board are not valid.
  DriftCheck(Calibration calibration, BoardSpec board, CheckOptions options = {});

  // Camera `camera`'s view at rig frame `frame` (refused detections are
  // ignored). A frame is compared once a frame 10 later is added, or by
  // Compare().
  void Add(int camera, std::int64_t frame, const BoardView& view);
  // Compares the frames added so far.
  void Compare();
  // Per camera, in calibration order (compares first).
  std::vector<CameraDrift> Result();
  int num_cameras() const { return static_cast<int>(calibration_.cameras.size()); }

 private:
  void CompareBefore(std::int64_t end);  // the frames before `end`, then forgets them

  Calibration calibration_;
  BoardSpec board_;
  CheckOptions options_;
  std::map<std::int64_t, std::map<int, BoardView>> pending_;  // frame -> camera -> view
  std::vector<std::vector<double>> errors_;                   // per camera, one per view
};

}  // namespace scanimate::calibration
