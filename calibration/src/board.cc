#include "scanimate/calibration/board.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "file_text.h"
#include "scanimate/core/error.h"

namespace scanimate::calibration {
namespace {

cv::Ptr<cv::aruco::CharucoBoard> MakeCvCharuco(const BoardSpec& board) {
  return cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                         static_cast<float>(board.square_length_m),
                                         static_cast<float>(board.marker_length_m),
                                         cv::aruco::getPredefinedDictionary(board.dictionary));
}

cv::Mat Grey(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// Mean grey level in a disc of radius `r` around `at`.
double MeanAround(const cv::Mat& grey, const Eigen::Vector2d& at, double r) {
  const int radius = std::max(1, static_cast<int>(r));
  const cv::Rect box(static_cast<int>(std::lround(at.x())) - radius,
                     static_cast<int>(std::lround(at.y())) - radius, 2 * radius + 1,
                     2 * radius + 1);
  const cv::Rect inside = box & cv::Rect(0, 0, grey.cols, grey.rows);
  if (inside.area() == 0) return 0;
  return cv::mean(grey(inside))[0];
}

double MinSpacing(const std::vector<Eigen::Vector2d>& pixels, int per_row) {
  double spacing = 1e9;
  for (std::size_t k = 0; k + 1 < pixels.size(); ++k) {
    if ((k + 1) % per_row == 0) continue;
    spacing = std::min(spacing, (pixels[k + 1] - pixels[k]).norm());
  }
  return spacing;
}

// Puts a checkerboard's corner order right: the rows' handedness (a mirror
// order is the rows reversed) and the half turn, told by the colour of the
// square at the first corner. False when the colours do not tell.
bool OrderCheckerboard(const cv::Mat& grey, const BoardSpec& board, BoardDetection* detection) {
  const int nx = board.InnerCornersX(), ny = board.InnerCornersY();
  auto at = [&](int i, int j) { return detection->pixels[static_cast<std::size_t>(j) * nx + i]; };
  const Eigen::Vector2d a = at(1, 0) - at(0, 0), b = at(0, 1) - at(0, 0);
  if (a.x() * b.y() - a.y() * b.x() <
      0) {  // mirrored: the printed face's x, y are left-handed here
    for (int j = 0; j < ny; ++j) {
      std::reverse(detection->pixels.begin() + static_cast<std::ptrdiff_t>(j) * nx,
                   detection->pixels.begin() + static_cast<std::ptrdiff_t>(j + 1) * nx);
    }
  }
  auto square_centre =
      [&](int i, int j) -> Eigen::Vector2d {  // the square right and below inner corner (i, j)
    return 0.25 * (at(i, j) + at(i + 1, j) + at(i, j + 1) + at(i + 1, j + 1));
  };
  const double r = 0.15 * MinSpacing(detection->pixels, nx);
  // The square below-right of corner (0,0) is printed square (1,1): the
  // first square's colour. Its neighbour has the other.
  const double first = MeanAround(grey, square_centre(0, 0), r);
  const double other =
      nx >= 3 ? MeanAround(grey, square_centre(1, 0), r) : MeanAround(grey, square_centre(0, 1), r);
  if (std::abs(first - other) < 10) return false;
  const bool looks_black = first < other;
  if (looks_black != board.first_square_black) {
    std::reverse(detection->pixels.begin(), detection->pixels.end());
    detection->turned = true;
  }
  return true;
}

void DetectCheckerboard(const cv::Mat& grey, const BoardSpec& board,
                        const DetectionOptions& options, BoardDetection* detection) {
  const cv::Size pattern(board.InnerCornersX(), board.InnerCornersY());
  const double scale = std::min(
      1.0, static_cast<double>(options.max_detection_side_px) / std::max(grey.cols, grey.rows));
  cv::Mat small = grey;
  if (scale < 1) cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  const int flags =
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(small, pattern, corners, flags)) {
    detection->reason = "board not found (" + std::to_string(pattern.width) + "x" +
                        std::to_string(pattern.height) + " inner corners)";
    return;
  }
  for (cv::Point2f& p : corners) p *= static_cast<float>(1.0 / scale);
  std::vector<Eigen::Vector2d> coarse;
  coarse.reserve(corners.size());
  for (const cv::Point2f& p : corners) coarse.emplace_back(p.x, p.y);
  const double spacing = MinSpacing(coarse, pattern.width);
  const int window = std::clamp(static_cast<int>(0.4 * spacing), 2, 15);
  cv::cornerSubPix(grey, corners, cv::Size(window, window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  for (std::size_t k = 0; k < corners.size(); ++k) {
    detection->ids.push_back(static_cast<int>(k));
    detection->pixels.emplace_back(corners[k].x, corners[k].y);
  }
  const bool ordered = OrderCheckerboard(grey, board, detection);
  if (board.IsAmbiguous() || !ordered) {
    if (options.refuse_ambiguous) {
      detection->reason =
          board.IsAmbiguous()
              ? "ambiguous: the board looks the same turned (squares " +
                    std::to_string(board.squares_x) + "x" + std::to_string(board.squares_y) +
                    "), so its corner order is unknown; use one with an odd and an "
                    "even side, or ChArUco"
              : "ambiguous: the squares' colours do not tell the board's orientation";
    }
  }
}

void DetectCharuco(const cv::Mat& grey, const BoardSpec& board, const DetectionOptions& options,
                   BoardDetection* detection) {
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = MakeCvCharuco(board);
  std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
  std::vector<int> marker_ids;
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  cv::aruco::detectMarkers(grey, charuco->dictionary, marker_corners, marker_ids, parameters,
                           rejected);
  if (marker_ids.empty()) {
    detection->reason = "board not found (no ArUco marker)";
    return;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, charuco, corners, ids);
  const std::size_t total = board.corners.size();
  if (ids.empty()) {
    detection->reason = "board not found (markers but no chessboard corner)";
    return;
  }
  // The interpolated corners refined on the image, in a window small enough
  // to keep the markers' edges out.
  double spacing = 1e9;
  for (std::size_t a = 0; a < corners.size(); ++a) {
    for (std::size_t b = a + 1; b < corners.size(); ++b) {
      spacing = std::min(spacing, static_cast<double>(cv::norm(corners[a] - corners[b])));
    }
  }
  const double margin =
      (board.square_length_m - board.marker_length_m) / (2 * board.square_length_m);
  const int window = std::clamp(static_cast<int>(0.8 * margin * spacing), 2, 10);
  cv::cornerSubPix(grey, corners, cv::Size(window, window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  for (std::size_t k = 0; k < ids.size(); ++k) {
    detection->ids.push_back(ids[k]);
    detection->pixels.emplace_back(corners[k].x, corners[k].y);
  }
  if (static_cast<double>(ids.size()) < options.min_corner_fraction * static_cast<double>(total)) {
    detection->reason =
        "partial: " + std::to_string(ids.size()) + " of " + std::to_string(total) +
        " corners seen (need " +
        std::to_string(static_cast<int>(std::ceil(options.min_corner_fraction * total))) + ")";
  }
}

}  // namespace

bool BoardSpec::IsAmbiguous() const {
  if (kind == BoardKind::kCharuco) return false;
  return (squares_x + squares_y) % 2 == 0 || squares_x == squares_y;
}

bool BoardSpec::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "board: " + reason;
    return false;
  };
  if (squares_x < 3 || squares_y < 3 || squares_x > 64 || squares_y > 64) {
    return fail("squares along x and y must be in 3..64 (2..63 inner corners)");
  }
  if (squares_x < 4 && squares_y < 4) return fail("at least one side needs 4 squares");
  if (!(square_length_m > 0 && square_length_m < 10)) return fail("square length out of range");
  if (kind == BoardKind::kCharuco) {
    if (!(marker_length_m > 0 && marker_length_m < square_length_m)) {
      return fail("the marker length must be in (0, square length)");
    }
    if (dictionary < 0 || dictionary > cv::aruco::DICT_APRILTAG_36h11) {
      return fail("dictionary is not a cv::aruco predefined dictionary");
    }
  }
  const std::size_t expected = static_cast<std::size_t>(squares_x - 1) * (squares_y - 1);
  if (corners.size() != expected) {
    return fail("holds " + std::to_string(corners.size()) + " corners, expected " +
                std::to_string(expected));
  }
  return true;
}

BoardSpec MakeCheckerboardSpec(int inner_x, int inner_y, double square_length_m) {
  BoardSpec board;
  board.kind = BoardKind::kCheckerboard;
  board.squares_x = inner_x + 1;
  board.squares_y = inner_y + 1;
  board.square_length_m = square_length_m;
  for (int j = 1; j <= inner_y; ++j) {
    for (int i = 1; i <= inner_x; ++i) {
      board.corners.emplace_back(i * square_length_m, j * square_length_m, 0);
    }
  }
  return board;
}

BoardSpec MakeCharucoSpec(int squares_x, int squares_y, double square_length_m,
                          double marker_length_m, int dictionary) {
  BoardSpec board;
  board.kind = BoardKind::kCharuco;
  board.squares_x = squares_x;
  board.squares_y = squares_y;
  board.square_length_m = square_length_m;
  board.marker_length_m = marker_length_m;
  board.dictionary = dictionary;
  // cv::aruco 4.6: corner (i, j) at (i + 1, j + 1) squares from the first
  // square's top-left, x fastest.
  for (int j = 1; j < squares_y; ++j) {
    for (int i = 1; i < squares_x; ++i) {
      board.corners.emplace_back(i * square_length_m, j * square_length_m, 0);
    }
  }
  return board;
}

BoardSpec ReadBoardJson(const std::filesystem::path& file) {
  const std::string text = internal::ReadFileText(file);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": not JSON: " + e.what());
  }
  auto fail = [&](const std::string& key, const std::string& what) -> void {
    throw InputError(file.string() + ": " + key + ": " + what);
  };
  auto number = [&](const char* key) {
    if (!json.is_object() || !json.contains(key) || !json[key].is_number())
      fail(key, "missing or not a number");
    return json[key].get<double>();
  };
  auto integer = [&](const char* key) {
    if (!json.is_object() || !json.contains(key) || !json[key].is_number_integer()) {
      fail(key, "missing or not an integer");
    }
    return json[key].get<int>();
  };
  if (!json.is_object() || !json.contains("kind") || !json["kind"].is_string()) {
    fail("kind", "missing (charuco or checkerboard)");
  }
  const std::string kind = json["kind"].get<std::string>();
  BoardSpec board;
  if (kind == "charuco") {
    board = MakeCharucoSpec(integer("squares_x"), integer("squares_y"), number("square_length_m"),
                            number("marker_length_m"), integer("dictionary"));
  } else if (kind == "checkerboard") {
    board = MakeCheckerboardSpec(integer("squares_x") - 1, integer("squares_y") - 1,
                                 number("square_length_m"));
  } else {
    fail("kind", "'" + kind + "' is not charuco or checkerboard");
  }
  if (json.contains("corners_in_board_frame")) {
    const nlohmann::json& corners = json["corners_in_board_frame"];
    if (!corners.is_array() || corners.size() != board.corners.size()) {
      fail("corners_in_board_frame",
           "expected " + std::to_string(board.corners.size()) + " corners");
    }
    for (std::size_t k = 0; k < corners.size(); ++k) {
      const nlohmann::json& c = corners[k];
      if (!c.is_array() || c.size() != 3 || !c[0].is_number() || !c[1].is_number() ||
          !c[2].is_number()) {
        fail("corners_in_board_frame[" + std::to_string(k) + "]", "expected [x, y, z]");
      }
      board.corners[k] =
          Eigen::Vector3d(c[0].get<double>(), c[1].get<double>(), c[2].get<double>());
    }
  }
  std::string why;
  if (!board.IsValid(&why)) throw InputError(file.string() + ": " + why);
  return board;
}

bool DetectionOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "DetectionOptions: " + reason;
    return false;
  };
  if (!(max_edge_width_px > 0)) return fail("max_edge_width_px must be positive");
  if (!(min_corner_fraction > 0 && min_corner_fraction <= 1)) {
    return fail("min_corner_fraction must be in (0, 1]");
  }
  if (!(border_margin_px >= 0)) return fail("border_margin_px must not be negative");
  if (max_detection_side_px < 320) return fail("max_detection_side_px must be at least 320");
  return true;
}

double EdgeWidthPx(const cv::Mat& grey, const std::vector<Eigen::Vector2d>& pixels,
                   double window_px) {
  const int half = std::max(2, static_cast<int>(window_px));
  std::vector<double> widths;
  for (const Eigen::Vector2d& p : pixels) {
    const cv::Rect box(static_cast<int>(std::lround(p.x())) - half,
                       static_cast<int>(std::lround(p.y())) - half, 2 * half + 1, 2 * half + 1);
    if ((box & cv::Rect(0, 0, grey.cols, grey.rows)) != box) continue;
    cv::Mat patch;
    grey(box).convertTo(patch, CV_32F);
    cv::Mat gx, gy, magnitude;
    cv::Sobel(patch, gx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(patch, gy, CV_32F, 0, 1, 3, 1.0 / 8);
    cv::magnitude(gx, gy, magnitude);
    double lo = 0, hi = 0, steepest = 0;
    cv::minMaxLoc(patch, &lo, &hi);
    cv::minMaxLoc(magnitude(cv::Rect(1, 1, magnitude.cols - 2, magnitude.rows - 2)), nullptr,
                  &steepest);
    if (steepest <= 0 || hi - lo < 20) continue;
    widths.push_back((hi - lo) / steepest);
  }
  if (widths.empty()) return 0;
  std::nth_element(widths.begin(), widths.begin() + static_cast<std::ptrdiff_t>(widths.size() / 2),
                   widths.end());
  return widths[widths.size() / 2];
}

BoardDetection DetectBoard(const cv::Mat& image, const BoardSpec& board,
                           const DetectionOptions& options) {
  BoardDetection detection;
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  if (!board.IsValid(&why)) throw std::invalid_argument(why);
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3)) {
    detection.reason = "not an 8-bit grey or colour image";
    return detection;
  }
  const cv::Mat grey = Grey(image);
  if (board.kind == BoardKind::kCheckerboard) {
    DetectCheckerboard(grey, board, options, &detection);
  } else {
    DetectCharuco(grey, board, options, &detection);
  }
  if (detection.pixels.empty()) return detection;
  // Partial: a corner at the image border (the board runs out of the view).
  for (const Eigen::Vector2d& p : detection.pixels) {
    if (p.x() < options.border_margin_px || p.y() < options.border_margin_px ||
        p.x() > grey.cols - 1 - options.border_margin_px ||
        p.y() > grey.rows - 1 - options.border_margin_px) {
      if (detection.reason.empty()) detection.reason = "partial: corners at the image border";
      break;
    }
  }
  double spacing = 1e9;
  for (std::size_t k = 1; k < detection.pixels.size(); ++k) {
    spacing = std::min(spacing, (detection.pixels[k] - detection.pixels[k - 1]).norm());
  }
  detection.edge_width_px =
      EdgeWidthPx(grey, detection.pixels, std::clamp(0.3 * spacing, 3.0, 12.0));
  if (detection.reason.empty() && detection.edge_width_px > options.max_edge_width_px) {
    char text[96];
    std::snprintf(text, sizeof text, "blurred: edges %.1f px wide (at most %.1f)",
                  detection.edge_width_px, options.max_edge_width_px);
    detection.reason = text;
  }
  detection.accepted = detection.reason.empty();
  return detection;
}

}  // namespace scanimate::calibration
