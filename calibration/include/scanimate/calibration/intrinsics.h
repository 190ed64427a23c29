#pragma once
// One camera's intrinsics (OpenCV's pinhole with k1 k2 p1 p2 k3) from its
// board views, each view accepted or refused with a reason, and the
// coverage of the image by the corners used.
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "scanimate/calibration/board.h"
#include "scanimate/core/camera.h"

namespace scanimate::calibration {

// One image of one camera: a label for messages ("cam01_03_int.jpg",
// "cam2 frame 40") and what the detector made of it.
struct BoardView {
  std::string label;
  std::int64_t frame_index = -1;  // a session's rig frame; -1 for loose images
  BoardDetection detection;
};

struct IntrinsicsOptions {
  int min_views = 4;           // accepted views needed
  bool fit_k3 = true;          // else k3 stays 0
  bool fit_tangential = true;  // else p1 = p2 = 0
  double outlier_view_px =
      2.0;  // a view whose mean error exceeds this is dropped and refitted once
  bool IsValid(std::string* why) const;
};

struct ViewError {
  std::string label;
  bool used = false;
  std::string reason;  // why not used
  int corners = 0;
  double mean_px = 0;  // reprojection error of its corners (used views)
  double p95_px = 0;
};

struct IntrinsicsResult {
  std::string camera;
  CameraIntrinsics intrinsics;
  double rms_px = 0;  // over every used corner
  double mean_px = 0;
  double p95_px = 0;
  std::vector<ViewError> views;  // every view, in input order
  // Used views: their index in the input and the board's pose in them.
  std::vector<std::size_t> used;
  std::vector<Eigen::Isometry3d> cam_from_board;
  // Coverage: the image cut into an 8 x 6 grid, the cells with a used corner.
  int coverage_cells = 0;
  int covered_cells = 0;
  std::string empty_regions;  // "top left, bottom right", or "" when every cell has corners
};

// Fits the intrinsics of `camera` (images of `image_size`). Throws
// InputError naming the camera when too few views are usable, listing
// each refused view's reason.
IntrinsicsResult CalibrateIntrinsics(const std::string& camera, cv::Size image_size,
                                     const std::vector<BoardView>& views, const BoardSpec& board,
                                     const IntrinsicsOptions& options = {});

// At most `count` of the accepted views, in input order, chosen to cover the
// image: the views whose corners fall in the least covered cells of the
// coverage grid first (a session holds many views of the image's middle).
std::vector<std::size_t> ChooseIntrinsicViews(const std::vector<BoardView>& views,
                                              cv::Size image_size, std::size_t count);

// A PNG of the image's coverage: the grid, cells shaded by corner count
// (red: none), every used corner drawn. Throws InputError naming the file.
void WriteCoveragePng(const std::filesystem::path& file, cv::Size image_size,
                      const std::vector<BoardView>& views, const IntrinsicsResult& result);

}  // namespace scanimate::calibration
