#pragma once
// Calibration boards and their detection in images: a plain checkerboard
// (cv::findChessboardCorners) or a ChArUco board (cv::aruco, OpenCV 4.6).
//
// The board frame is OpenCV's (and sim/calibration_board.h's): the board in
// z = 0, x along the printed columns, y down the printed rows; the printed
// face is seen from -z.
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace scanimate::calibration {

enum class BoardKind { kCheckerboard, kCharuco };

struct BoardSpec {
  BoardKind kind = BoardKind::kCheckerboard;
  int squares_x = 0;               // squares along x (columns); inner corners squares_x - 1
  int squares_y = 0;               // and along y (rows)
  double square_length_m = 0;      // side of one square
  double marker_length_m = 0;      // ChArUco: side of a marker
  int dictionary = 0;              // ChArUco: cv::aruco predefined dictionary (0 = DICT_4X4_50)
  bool first_square_black = true;  // checkerboard: the printed top-left square is black
  // Inner corners in the board frame (metres), in detection order: ChArUco
  // corner id; checkerboard row by row, x fastest. Filled by the makers below.
  std::vector<Eigen::Vector3d> corners;

  int InnerCornersX() const { return squares_x - 1; }
  int InnerCornersY() const { return squares_y - 1; }
  // A checkerboard that looks the same after a half turn (squares_x +
  // squares_y even) or a quarter turn (square): its corner order is ambiguous.
  bool IsAmbiguous() const;
  bool IsValid(std::string* why) const;
};

// A checkerboard of `inner_x` x `inner_y` inner corners (Pose2Sim's "4x7").
BoardSpec MakeCheckerboardSpec(int inner_x, int inner_y, double square_length_m);
BoardSpec MakeCharucoSpec(int squares_x, int squares_y, double square_length_m,
                          double marker_length_m, int dictionary);
// The simulator's groundtruth/board.json (sim/studio.h), its corners as
// written. Throws InputError naming the file and key.
BoardSpec ReadBoardJson(const std::filesystem::path& file);

struct DetectionOptions {
  double max_edge_width_px = 6.0;    // blurred: a median edge wider than this is refused
  double min_corner_fraction = 0.5;  // ChArUco partial: fewer of its corners are refused
  double border_margin_px = 2.0;     // partial: a corner this near the image border
  bool refuse_ambiguous = true;      // a symmetric checkerboard (its order unknown) is refused
  int max_detection_side_px = 1280;  // the coarse search runs on an image scaled to this
  bool IsValid(std::string* why) const;
};

// For a session's many frames, most without a board: the coarse search on
// images of at most 640 pixels, 4-5 times faster on 1280x960 (a studio's
// floor tiles pass OpenCV's fast check, so the full search runs on most
// frames), the corners still refined at full resolution.
inline DetectionOptions SessionDetection() {
  DetectionOptions options;
  options.max_detection_side_px = 640;
  return options;
}

struct BoardDetection {
  bool accepted = false;
  std::string reason;    // why refused: "board not found", "blurred: ...", "partial: ..."
  std::vector<int> ids;  // indices into BoardSpec::corners
  std::vector<Eigen::Vector2d> pixels;  // each corner's pixel (OpenCV's convention)
  double edge_width_px = 0;             // median width of the board's edges (blur)
  bool turned = false;  // the detector's order was a half turn off; it was put right
};

// `image` CV_8UC1 or CV_8UC3. Never throws for a bad image: says why.
BoardDetection DetectBoard(const cv::Mat& image, const BoardSpec& board,
                           const DetectionOptions& options = {});

// The median edge width (pixels, about 2.5 sigma of a Gaussian blur) around
// `pixels` in a grey image: the contrast over the steepest gradient.
double EdgeWidthPx(const cv::Mat& grey, const std::vector<Eigen::Vector2d>& pixels,
                   double window_px);

}  // namespace scanimate::calibration
