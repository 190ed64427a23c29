// Board detection and intrinsics on synthetic views: the printed board
// (sim/calibration_board.h) seen through a known pinhole camera.
#include "scanimate/calibration/board.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "scanimate/calibration/intrinsics.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/calibration_board.h"

namespace scanimate::calibration {
namespace {

struct Pinhole {
  cv::Size size{640, 480};
  double f = 560, cx = 319.5, cy = 239.5;
};

// The printed board's texture seen by the pinhole with the board at
// `cam_from_board`; `truth` gets every corner's true pixel.
cv::Mat View(const sim::BoardProp& prop, const std::vector<Eigen::Vector3d>& corners,
             const Pinhole& camera, const Eigen::Isometry3d& cam_from_board,
             std::vector<Eigen::Vector2d>* truth) {
  const double ppm = prop.texture_bgr.cols / prop.width_m;  // texture pixels per metre
  Eigen::Matrix3d K;
  K << camera.f, 0, camera.cx, 0, camera.f, camera.cy, 0, 0, 1;
  Eigen::Matrix3d board_plane;  // board (x, y, 1) in metres -> camera
  board_plane << cam_from_board.linear().col(0), cam_from_board.linear().col(1),
      cam_from_board.translation();
  // Texture pixel (centre convention) -> metres: (u + 0.5) / ppm.
  Eigen::Matrix3d metres_from_texture;
  metres_from_texture << 1 / ppm, 0, 0.5 / ppm, 0, 1 / ppm, 0.5 / ppm, 0, 0, 1;
  const Eigen::Matrix3d H = K * board_plane * metres_from_texture;
  cv::Mat h(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) h.at<double>(i, j) = H(i, j);
  }
  cv::Mat image;
  cv::warpPerspective(prop.texture_bgr, image, h, camera.size, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(128, 128, 128));
  truth->clear();
  for (const Eigen::Vector3d& corner : corners) {
    const Eigen::Vector3d p = K * (cam_from_board * corner);
    truth->emplace_back(p.x() / p.z(), p.y() / p.z());
  }
  return image;
}

// The board `distance` ahead, turned by `yaw`/`pitch` about its middle.
Eigen::Isometry3d BoardPose(const sim::BoardProp& prop, double distance, double yaw, double pitch,
                            double roll) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                   Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                      .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0, 0, distance) -
                       pose.linear() * Eigen::Vector3d(prop.width_m / 2, prop.height_m / 2, 0);
  return pose;
}

BoardSpec SpecOf(const sim::CheckerboardOptions& options, const sim::BoardProp& prop) {
  BoardSpec board =
      MakeCheckerboardSpec(options.squares_x - 1, options.squares_y - 1, options.square_length_m);
  board.corners = prop.corners;
  return board;
}

double WorstError(const BoardDetection& d, const std::vector<Eigen::Vector2d>& truth) {
  double worst = 0;
  for (std::size_t k = 0; k < d.ids.size(); ++k) {
    worst = std::max(worst, (d.pixels[k] - truth[static_cast<std::size_t>(d.ids[k])]).norm());
  }
  return worst;
}

sim::CheckerboardOptions SmallCheckerboard() {
  sim::CheckerboardOptions options;  // 9 x 6 squares: not symmetric
  options.square_length_m = 0.04;
  options.margin_m = 0.04;
  options.pixels_per_square = 48;
  return options;
}

TEST(BoardTest, CheckerboardCornersAreFoundInOrder) {
  const sim::CheckerboardOptions options = SmallCheckerboard();
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  std::vector<Eigen::Vector2d> truth;
  const cv::Mat image = View(prop, prop.corners, {}, BoardPose(prop, 0.8, 0.3, -0.2, 0.1), &truth);
  const BoardDetection d = DetectBoard(image, board);
  ASSERT_TRUE(d.accepted) << d.reason;
  ASSERT_EQ(d.ids.size(), board.corners.size());
  EXPECT_LT(WorstError(d, truth), 0.5);
  EXPECT_GT(d.edge_width_px, 0.5);
  EXPECT_LT(d.edge_width_px, 4.0);
}

// The board at any roll, upside down included: corner 0 is the printed
// corner 0. And told that the first square is white, the detector's order
// is a half turn off that board's: it is reversed, every time.
TEST(BoardTest, AHalfTurnedBoardIsPutRight) {
  const sim::CheckerboardOptions options = SmallCheckerboard();
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  BoardSpec inverted = board;
  inverted.first_square_black = false;
  for (double roll : {0.0, M_PI, M_PI / 2, -M_PI / 2 + 0.2, M_PI - 0.3}) {
    std::vector<Eigen::Vector2d> truth;
    const cv::Mat image =
        View(prop, prop.corners, {}, BoardPose(prop, 0.9, -0.2, 0.25, roll), &truth);
    const BoardDetection d = DetectBoard(image, board);
    ASSERT_TRUE(d.accepted) << "roll " << roll << ": " << d.reason;
    EXPECT_LT(WorstError(d, truth), 0.5) << "roll " << roll;
    const BoardDetection t = DetectBoard(image, inverted);
    ASSERT_TRUE(t.accepted) << "roll " << roll << ": " << t.reason;
    const std::vector<Eigen::Vector2d> reversed(truth.rbegin(), truth.rend());
    EXPECT_LT(WorstError(t, reversed), 0.5) << "roll " << roll;
    EXPECT_NE(d.turned, t.turned) << "roll " << roll;
  }
}

// 8 x 6 squares look the same turned half way: refused, not guessed.
TEST(BoardTest, ASymmetricCheckerboardIsRefusedAsAmbiguous) {
  sim::CheckerboardOptions options = SmallCheckerboard();
  options.squares_x = 8;
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  EXPECT_TRUE(board.IsAmbiguous());
  std::vector<Eigen::Vector2d> truth;
  const cv::Mat image = View(prop, prop.corners, {}, BoardPose(prop, 0.8, 0.2, 0.1, M_PI), &truth);
  const BoardDetection d = DetectBoard(image, board);
  EXPECT_FALSE(d.accepted);
  EXPECT_EQ(d.reason.rfind("ambiguous: the board looks the same turned (squares 8x6)", 0), 0u)
      << d.reason;
  DetectionOptions lenient;
  lenient.refuse_ambiguous = false;  // intrinsics alone do not care about the order
  EXPECT_TRUE(DetectBoard(image, board, lenient).accepted);
}

TEST(BoardTest, BlurredPartialAndEmptyViewsAreRefusedWithAReason) {
  const sim::CheckerboardOptions options = SmallCheckerboard();
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  std::vector<Eigen::Vector2d> truth;
  const cv::Mat sharp = View(prop, prop.corners, {}, BoardPose(prop, 0.7, 0.1, 0.1, 0.05), &truth);
  cv::Mat blurred;
  cv::GaussianBlur(sharp, blurred, cv::Size(0, 0), 4.0);
  const BoardDetection b = DetectBoard(blurred, board);
  EXPECT_FALSE(b.accepted);
  EXPECT_TRUE(b.reason.rfind("blurred: edges", 0) == 0 || b.reason.rfind("board not found", 0) == 0)
      << b.reason;
  // Half the board off the image's left edge.
  Eigen::Isometry3d off = BoardPose(prop, 0.6, 0.0, 0.0, 0.0);
  off.translation().x() -= 0.3;
  const BoardDetection p = DetectBoard(View(prop, prop.corners, {}, off, &truth), board);
  EXPECT_FALSE(p.accepted);
  EXPECT_TRUE(p.reason.rfind("partial", 0) == 0 || p.reason.rfind("board not found", 0) == 0)
      << p.reason;
  const BoardDetection e = DetectBoard(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)), board);
  EXPECT_FALSE(e.accepted);
  EXPECT_EQ(e.reason, "board not found (8x5 inner corners)");
}

TEST(BoardTest, CharucoCornersCarryTheirIdsAndPartialViewsAreRefused) {
  sim::CharucoBoardOptions options;
  options.pixels_per_square = 64;
  const sim::BoardProp prop = sim::MakeCharucoBoard(options);
  BoardSpec board = MakeCharucoSpec(options.squares_x, options.squares_y, options.square_length_m,
                                    options.marker_length_m, options.dictionary);
  board.corners = prop.corners;
  std::vector<Eigen::Vector2d> truth;
  const cv::Mat image = View(prop, prop.corners, {}, BoardPose(prop, 1.0, 0.3, 0.2, 2.5), &truth);
  const BoardDetection d = DetectBoard(image, board);
  ASSERT_TRUE(d.accepted) << d.reason;
  EXPECT_EQ(d.ids.size(), board.corners.size());
  EXPECT_LT(WorstError(d, truth), 0.5);
  Eigen::Isometry3d off = BoardPose(prop, 0.9, 0.0, 0.0, 0.0);
  off.translation().x() -= 0.6;
  const BoardDetection p = DetectBoard(View(prop, prop.corners, {}, off, &truth), board);
  EXPECT_FALSE(p.accepted);
  EXPECT_TRUE(p.reason.rfind("partial", 0) == 0 || p.reason.rfind("board not found", 0) == 0)
      << p.reason;
}

std::vector<BoardView> Views(const sim::BoardProp& prop, const BoardSpec& board,
                             const Pinhole& camera, int count) {
  std::vector<BoardView> views;
  std::mt19937 random(3);
  std::uniform_real_distribution<double> angle(-0.5, 0.5);
  for (int v = 0; v < count; ++v) {
    std::vector<Eigen::Vector2d> truth;
    Eigen::Isometry3d pose =
        BoardPose(prop, 0.7 + 0.05 * v, angle(random), angle(random), angle(random));
    pose.translation().x() += 0.08 * ((v % 3) - 1);
    pose.translation().y() += 0.06 * (((v / 3) % 3) - 1);
    BoardView view;
    view.label = "view " + std::to_string(v);
    view.detection = DetectBoard(View(prop, prop.corners, camera, pose, &truth), board);
    views.push_back(view);
  }
  return views;
}

TEST(IntrinsicsTest, APinholeIsRecoveredFromItsViews) {
  const sim::CheckerboardOptions options = SmallCheckerboard();
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  const Pinhole camera;
  const std::vector<BoardView> views = Views(prop, board, camera, 9);
  IntrinsicsOptions fit;
  fit.fit_k3 = false;
  const IntrinsicsResult result = CalibrateIntrinsics("cam0", camera.size, views, board, fit);
  EXPECT_GE(result.used.size(), 7u);
  EXPECT_NEAR(result.intrinsics.fx, camera.f, 0.005 * camera.f);
  EXPECT_NEAR(result.intrinsics.fy, camera.f, 0.005 * camera.f);
  EXPECT_NEAR(result.intrinsics.cx, camera.cx, 3.0);
  EXPECT_NEAR(result.intrinsics.cy, camera.cy, 3.0);
  EXPECT_LT(result.rms_px, 0.3);
  EXPECT_GT(result.covered_cells, 10);
  EXPECT_EQ(result.views.size(), views.size());
}

TEST(IntrinsicsTest, TooFewViewsAreRefusedNamingTheCameraAndEachReason) {
  const sim::CheckerboardOptions options = SmallCheckerboard();
  const sim::BoardProp prop = sim::MakeCheckerboard(options);
  const BoardSpec board = SpecOf(options, prop);
  std::vector<BoardView> views = Views(prop, board, Pinhole{}, 2);
  BoardView blank;
  blank.label = "blank.png";
  blank.detection = DetectBoard(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), board);
  views.push_back(blank);
  try {
    CalibrateIntrinsics("cam7", cv::Size(640, 480), views, board);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "camera 'cam7': 2 usable board views of 3 (needs 4); blank.png: board not "
              "found (8x5 inner corners)");
  }
}

}  // namespace
}  // namespace scanimate::calibration
