#pragma once
// The live calibration view (`scanimate calibrate live`): the acquire
// daemons' preview images of a board being waved, per camera the views kept,
// the coverage of its image, its intrinsics' error refitted as views come,
// and, with a stored calibration, its drift against the other cameras
// (check.h). Knows nothing of sockets: the command feeds it the previews.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanimate/calibration/board.h"
#include "scanimate/calibration/check.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/core/camera.h"

namespace scanimate::calibration {

struct LiveOptions {
  DetectionOptions detection = SessionDetection();
  CheckOptions check;
  int detect_every = 5;    // frames: a camera's previews looked at (25 fps: 5 a second)
  double min_move = 0.03;  // of the image's diagonal: the board moved since the last view kept
  int max_intrinsic_views = 40;
  bool IsValid(std::string* why) const;
};

struct LiveCameraState {
  std::string camera;
  std::int64_t previews = 0;  // received
  std::int64_t looked = 0;    // detected on
  std::int64_t accepted = 0;  // board found and accepted
  int views = 0;              // kept for the intrinsics (the board had moved; at most 4x a fit's)
  int covered_cells = 0, coverage_cells = 0;
  std::string empty_regions;         // "top left, ..." or ""
  double rms_px = -1;                // the intrinsics' fit; -1 until enough views
  std::string last_refusal;          // the latest view's reason, when it was refused
  std::optional<CameraDrift> drift;  // with a stored calibration
};

class LiveCalibration {
 public:
  // `stored`: the calibration to check against (and its camera names), or
  // none. Throws InputError when the options or the board are not valid.
  LiveCalibration(BoardSpec board, std::optional<Calibration> stored, LiveOptions options = {});

  // Camera `camera`'s preview (grey or BGR, any size) of rig frame `frame`,
  // whose full image is `full_size`: the board's corners are found on the
  // preview and scaled to the full image.
  void AddPreview(int camera, std::int64_t frame, const cv::Mat& preview, cv::Size full_size);

  // Refits the intrinsics of the cameras with new views; every camera seen.
  std::vector<LiveCameraState> Update();

  // coverage_<camera>.png for each camera with a fit, into `folder`.
  void WriteCoverage(const std::filesystem::path& folder) const;

 private:
  struct Camera {
    LiveCameraState state;
    cv::Size full_size;
    std::vector<BoardView> views;  // kept
    bool refit = false;
    std::optional<IntrinsicsResult> fit;
    std::vector<BoardView> fitted_views;
  };
  Camera& At(int camera);

  BoardSpec board_;
  std::optional<Calibration> stored_;
  LiveOptions options_;
  std::optional<DriftCheck> drift_;
  std::map<int, Camera> cameras_;
};

}  // namespace scanimate::calibration
