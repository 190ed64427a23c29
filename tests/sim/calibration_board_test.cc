#include "scanimate/sim/calibration_board.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace scanimate::sim {
namespace {

// Texture pixel (edge coordinates: (0,0) the image's top-left corner) of a
// board-frame point, through the mesh's own uv mapping (bilinear on the
// tessellated quad).
cv::Point2d TexturePixel(const BoardProp& board, const Eigen::Vector3d& point) {
  return {point.x() / board.width_m * board.texture_bgr.cols,
          point.y() / board.height_m * board.texture_bgr.rows};
}

void ExpectPlanarQuad(const BoardProp& board) {
  ASSERT_GT(board.mesh.F.rows(), 0);
  ASSERT_EQ(board.uv.rows(), board.mesh.V.rows());
  EXPECT_EQ(board.mesh.V.col(2).cwiseAbs().maxCoeff(), 0);
  EXPECT_NEAR(board.mesh.V.col(0).maxCoeff(), board.width_m, 1e-12);
  EXPECT_NEAR(board.mesh.V.col(1).maxCoeff(), board.height_m, 1e-12);
  for (Eigen::Index v = 0; v < board.mesh.V.rows(); ++v) {
    EXPECT_NEAR(board.uv(v, 0), board.mesh.V(v, 0) / board.width_m, 1e-12);
    EXPECT_NEAR(board.uv(v, 1), board.mesh.V(v, 1) / board.height_m, 1e-12);
  }
  // The printed side faces -z.
  for (Eigen::Index f = 0; f < board.mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = board.mesh.V.row(board.mesh.F(f, 0));
    const Eigen::Vector3d b = board.mesh.V.row(board.mesh.F(f, 1));
    const Eigen::Vector3d c = board.mesh.V.row(board.mesh.F(f, 2));
    EXPECT_LT((b - a).cross(c - a).z(), 0);
  }
  EXPECT_NEAR(board.width_m / board.height_m,
              static_cast<double>(board.texture_bgr.cols) / board.texture_bgr.rows, 1e-9);
}

TEST(CalibrationBoardTest, CharucoCornersAreWhereOpenCvFindsThem) {
  CharucoBoardOptions options;
  const BoardProp board = MakeCharucoBoard(options);
  ExpectPlanarQuad(board);
  EXPECT_EQ(board.corners.size(),
            static_cast<std::size_t>((options.squares_x - 1) * (options.squares_y - 1)));
  EXPECT_EQ(board.texture_bgr.type(), CV_8UC3);
  cv::Mat grey;
  cv::cvtColor(board.texture_bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Mat padded;
  cv::copyMakeBorder(grey, padded, 20, 20, 20, 20, cv::BORDER_CONSTANT, cv::Scalar(255));
  const auto dictionary = cv::aruco::getPredefinedDictionary(options.dictionary);
  const auto charuco = cv::aruco::CharucoBoard::create(
      options.squares_x, options.squares_y, static_cast<float>(options.square_length_m),
      static_cast<float>(options.marker_length_m), dictionary);
  std::vector<std::vector<cv::Point2f>> markers;
  std::vector<int> ids;
  cv::aruco::detectMarkers(padded, dictionary, markers, ids);
  EXPECT_EQ(ids.size(), charuco->ids.size());
  std::vector<cv::Point2f> corners;
  std::vector<int> corner_ids;
  cv::aruco::interpolateCornersCharuco(markers, ids, padded, charuco, corners, corner_ids);
  ASSERT_EQ(corner_ids.size(), board.corners.size());
  for (std::size_t k = 0; k < corners.size(); ++k) {
    const cv::Point2d expected = TexturePixel(board, board.corners[corner_ids[k]]);
    // Detected positions are pixel-centre coordinates: edge coordinates - 0.5.
    EXPECT_NEAR(corners[k].x - 20, expected.x - 0.5, 0.6) << corner_ids[k];
    EXPECT_NEAR(corners[k].y - 20, expected.y - 0.5, 0.6) << corner_ids[k];
  }
}

TEST(CalibrationBoardTest, CheckerboardCornersAreWhereOpenCvFindsThem) {
  CheckerboardOptions options;
  const BoardProp board = MakeCheckerboard(options);
  ExpectPlanarQuad(board);
  ASSERT_EQ(board.corners.size(),
            static_cast<std::size_t>((options.squares_x - 1) * (options.squares_y - 1)));
  cv::Mat grey;
  cv::cvtColor(board.texture_bgr, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> found;
  ASSERT_TRUE(cv::findChessboardCorners(
      grey, cv::Size(options.squares_x - 1, options.squares_y - 1), found));
  ASSERT_EQ(found.size(), board.corners.size());
  // Same set of points (OpenCV may start from either end).
  for (const Eigen::Vector3d& corner : board.corners) {
    const cv::Point2d expected = TexturePixel(board, corner);
    double nearest = 1e9;
    for (const cv::Point2f& f : found) {
      nearest = std::min(nearest, std::hypot(f.x - (expected.x - 0.5), f.y - (expected.y - 0.5)));
    }
    EXPECT_LT(nearest, 0.6);
  }
  // Physical size: squares plus the margin.
  EXPECT_NEAR(board.width_m, options.squares_x * options.square_length_m + 2 * options.margin_m,
              1e-9);
}

TEST(CalibrationBoardTest, OptionsAreChecked) {
  std::string why;
  CharucoBoardOptions charuco;
  EXPECT_TRUE(charuco.IsValid(&why)) << why;
  charuco.marker_length_m = charuco.square_length_m;
  EXPECT_FALSE(charuco.IsValid(&why));
  EXPECT_THROW(MakeCharucoBoard(charuco), std::invalid_argument);
  charuco = CharucoBoardOptions{};
  charuco.squares_x = 20;
  charuco.squares_y = 20;  // 200 markers: more than DICT_4X4_50 holds
  EXPECT_FALSE(charuco.IsValid(&why));
  CheckerboardOptions checker;
  checker.squares_x = 1;
  EXPECT_FALSE(checker.IsValid(&why));
  EXPECT_THROW(MakeCheckerboard(checker), std::invalid_argument);
}

}  // namespace
}  // namespace scanimate::sim
