#include "scanimate/sim/calibration_board.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

namespace scanimate::sim {
namespace {

// A width x height quad in z = 0 from the origin, `n` x `n` quads, uv over
// [0,1]^2 with v down y.
BoardProp TessellatedQuad(double width, double height, int n) {
  BoardProp board;
  board.width_m = width;
  board.height_m = height;
  const int side = n + 1;
  board.mesh.V.resize(side * side, 3);
  board.uv.resize(side * side, 2);
  for (int j = 0; j < side; ++j) {
    for (int i = 0; i < side; ++i) {
      const int v = j * side + i;
      const double u = static_cast<double>(i) / n, w = static_cast<double>(j) / n;
      board.mesh.V.row(v) << u * width, w * height, 0;
      board.uv.row(v) << u, w;
    }
  }
  // Counter-clockwise seen from -z (the printed side): outward normal -z.
  board.mesh.F.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * side + i, b = a + 1, c = a + side, d = c + 1;
      board.mesh.F.row(f++) << a, c, b;
      board.mesh.F.row(f++) << b, c, d;
    }
  }
  return board;
}

int Pixels(double metres, double pixels_per_metre) {
  return static_cast<int>(std::lround(metres * pixels_per_metre));
}

}  // namespace

bool CharucoBoardOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "CharucoBoardOptions: " + reason;
    return false;
  };
  if (squares_x < 2 || squares_y < 2 || squares_x > 64 || squares_y > 64) {
    return fail("squares_x and squares_y must be in 2..64");
  }
  if (!(square_length_m > 0 && square_length_m < 10)) return fail("square_length_m out of range");
  if (!(marker_length_m > 0 && marker_length_m < square_length_m)) {
    return fail("marker_length_m must be in (0, square_length_m)");
  }
  if (dictionary < 0 || dictionary > cv::aruco::DICT_APRILTAG_36h11) {
    return fail("dictionary is not a cv::aruco predefined dictionary");
  }
  if (!(margin_m >= 0 && margin_m < 10)) return fail("margin_m out of range");
  if (pixels_per_square < 8 || pixels_per_square > 512) {
    return fail("pixels_per_square must be in 8..512");
  }
  if (tessellation < 1 || tessellation > 256) return fail("tessellation must be in 1..256");
  const int markers = squares_x * squares_y / 2;
  if (markers > cv::aruco::getPredefinedDictionary(dictionary)->bytesList.rows) {
    return fail("the dictionary holds fewer markers than the board needs");
  }
  return true;
}

bool CheckerboardOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "CheckerboardOptions: " + reason;
    return false;
  };
  if (squares_x < 2 || squares_y < 2 || squares_x > 64 || squares_y > 64) {
    return fail("squares_x and squares_y must be in 2..64");
  }
  if (!(square_length_m > 0 && square_length_m < 10)) return fail("square_length_m out of range");
  if (!(margin_m >= 0 && margin_m < 10)) return fail("margin_m out of range");
  if (pixels_per_square < 4 || pixels_per_square > 512) {
    return fail("pixels_per_square must be in 4..512");
  }
  if (tessellation < 1 || tessellation > 256) return fail("tessellation must be in 1..256");
  return true;
}

BoardProp MakeCharucoBoard(const CharucoBoardOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const double pixels_per_metre = options.pixels_per_square / options.square_length_m;
  const int margin_px = Pixels(options.margin_m, pixels_per_metre);
  // The printed size follows the pixel grid exactly, so texture and geometry agree.
  const int squares_w = options.squares_x * options.pixels_per_square;
  const int squares_h = options.squares_y * options.pixels_per_square;
  const double margin = margin_px / pixels_per_metre;
  BoardProp board = TessellatedQuad(options.square_length_m * options.squares_x + 2 * margin,
                                    options.square_length_m * options.squares_y + 2 * margin,
                                    options.tessellation);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      options.squares_x, options.squares_y, static_cast<float>(options.square_length_m),
      static_cast<float>(options.marker_length_m),
      cv::aruco::getPredefinedDictionary(options.dictionary));
  cv::Mat grey;
  charuco->draw(cv::Size(squares_w + 2 * margin_px, squares_h + 2 * margin_px), grey, margin_px, 1);
  cv::cvtColor(grey, board.texture_bgr, cv::COLOR_GRAY2BGR);
  // cv::aruco (4.6) puts board point (x, y) at image position (x, y) scaled,
  // the first square's top-left at the origin.
  for (const cv::Point3f& corner : charuco->chessboardCorners) {
    board.corners.emplace_back(margin + corner.x, margin + corner.y, 0);
  }
  return board;
}

BoardProp MakeCheckerboard(const CheckerboardOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const double pixels_per_metre = options.pixels_per_square / options.square_length_m;
  const int margin_px = Pixels(options.margin_m, pixels_per_metre);
  const double margin = margin_px / pixels_per_metre;
  const int s = options.pixels_per_square;
  BoardProp board = TessellatedQuad(options.square_length_m * options.squares_x + 2 * margin,
                                    options.square_length_m * options.squares_y + 2 * margin,
                                    options.tessellation);
  board.texture_bgr = cv::Mat(options.squares_y * s + 2 * margin_px,
                              options.squares_x * s + 2 * margin_px, CV_8UC3, cv::Scalar::all(255));
  for (int j = 0; j < options.squares_y; ++j) {
    for (int i = 0; i < options.squares_x; ++i) {
      if ((i + j) % 2 != 0) continue;
      board.texture_bgr(cv::Rect(margin_px + i * s, margin_px + j * s, s, s))
          .setTo(cv::Scalar::all(0));
    }
  }
  for (int j = 1; j < options.squares_y; ++j) {
    for (int i = 1; i < options.squares_x; ++i) {
      board.corners.emplace_back(margin + i * options.square_length_m,
                                 margin + j * options.square_length_m, 0);
    }
  }
  return board;
}

}  // namespace scanimate::sim
