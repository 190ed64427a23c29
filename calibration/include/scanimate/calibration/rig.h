#pragma once
// The whole rig from simultaneous board views: each camera's intrinsics
// (given), a first guess of every camera's pose by chaining pairwise poses
// through the camera graph (a maximum spanning tree over shared views), then
// a bundle adjustment in Ceres over every camera and board pose with a
// Huber loss, intrinsics optionally refined. The world is put on the floor
// (docs/calibration.md "World frame"): metres come from the board.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "scanimate/calibration/intrinsics.h"
#include "scanimate/core/camera.h"

namespace scanimate::calibration {

struct RigOptions {
  bool refine_intrinsics = false;           // also adjust fx fy cx cy k1 k2 p1 p2 k3
  double huber_px = 1.0;                    // the robust loss's scale
  int max_iterations = 100;                 // Ceres iterations
  std::optional<std::int64_t> floor_frame;  // the board lies on the floor in this frame
  double outlier_view_px = 1.0;             // a view above this and 3x its camera's median is named
  int min_shared_views = 2;                 // to trust a pair of cameras' relative pose
  bool IsValid(std::string* why) const;
};

struct CameraError {
  std::string camera;
  int views = 0;
  int corners = 0;
  double mean_px = 0;
  double p95_px = 0;
  std::string verdict;  // one line: "good: ...", "check: ...", "poor: ..."
};

struct ViewReprojection {
  std::string camera;
  std::int64_t frame_index = 0;
  int corners = 0;
  double mean_px = 0;
  double p95_px = 0;
  bool outlier = false;
};

struct RigResult {
  Calibration calibration;              // world: metres, y up, floor y = 0
  std::vector<CameraError> cameras;     // in camera order
  std::vector<ViewReprojection> views;  // every view used
  double mean_px = 0;                   // over every corner
  double p95_px = 0;
  double initial_mean_px = 0;                                  // of the chained first guess
  std::map<std::int64_t, Eigen::Isometry3d> world_from_board;  // per frame used
  std::string floor;                                           // how the floor was found
  std::string solver;                                          // Ceres's one-line summary
};

// `views[c]`: camera c's board views with their frame index (the same index
// is the same instant in every camera). Throws InputError naming the camera
// that never sees the board, or sees it with no other camera.
RigResult CalibrateRig(const std::vector<std::string>& names,
                       const std::vector<CameraIntrinsics>& intrinsics,
                       const std::vector<std::vector<BoardView>>& views, const BoardSpec& board,
                       const RigOptions& options = {});

}  // namespace scanimate::calibration
