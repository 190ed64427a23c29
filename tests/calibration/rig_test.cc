// The rig's extrinsics and bundle adjustment on synthetic detections: the
// board's corners projected by a known rig, with noise.
#include "scanimate/calibration/rig.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "scanimate/core/error.h"
#include "scanimate/sim/rig.h"

namespace scanimate::calibration {
namespace {

struct Footage {
  Calibration truth;
  BoardSpec board = MakeCharucoSpec(7, 5, 0.1, 0.075, 0);
  std::vector<std::vector<BoardView>> views;
  std::vector<std::string> names;
  std::vector<CameraIntrinsics> intrinsics;
};

// `cameras` cameras of sim's rig; the board moves and turns at chest
// height; each camera sees it when its printed face is towards it.
Footage MakeFootage(int cameras, int frames, double noise_px, unsigned seed = 1) {
  sim::RigOptions rig;
  rig.num_cameras = cameras;
  Footage footage;
  footage.truth = sim::MakeRig(rig);
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0, noise_px);
  footage.views.resize(cameras);
  for (const Camera& camera : footage.truth.cameras) {
    footage.names.push_back(camera.name);
    footage.intrinsics.push_back(camera.intrinsics);
  }
  for (int f = 0; f < frames; ++f) {
    const double yaw = 2 * M_PI * f / frames;
    Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d outward(std::sin(yaw), 0, std::cos(yaw));
    Eigen::Matrix3d r;
    r.col(2) = -outward;
    r.col(1) = -Eigen::Vector3d::UnitY();
    r.col(0) = r.col(1).cross(r.col(2));
    world_from_board.linear() =
        r * Eigen::AngleAxisd(0.3 * std::sin(3.0 * f), Eigen::Vector3d::UnitX()).toRotationMatrix();
    world_from_board.translation() =
        Eigen::Vector3d(0.4 * std::sin(0.7 * f), 1.0 + 0.3 * std::cos(0.5 * f),
                        0.3 * std::cos(0.9 * f)) -
        world_from_board.linear() * Eigen::Vector3d(0.35, 0.25, 0);
    for (int c = 0; c < cameras; ++c) {
      const Camera& camera = footage.truth.cameras[c];
      const Eigen::Vector3d normal = -world_from_board.linear().col(2);  // the printed face's
      if (normal.dot(camera.CentreInWorld() - world_from_board.translation()) <= 0.3) continue;
      BoardView view;
      view.frame_index = f;
      view.label = camera.name + " frame " + std::to_string(f);
      for (std::size_t k = 0; k < footage.board.corners.size(); ++k) {
        Eigen::Vector2d pixel;
        if (!camera.Project(world_from_board * footage.board.corners[k], &pixel)) continue;
        if (pixel.x() < 0 || pixel.y() < 0 || pixel.x() > 639 || pixel.y() > 479) continue;
        view.detection.ids.push_back(static_cast<int>(k));
        view.detection.pixels.push_back(pixel + Eigen::Vector2d(noise(random), noise(random)));
      }
      view.detection.accepted = view.detection.ids.size() >= 12;
      footage.views[c].push_back(view);
    }
  }
  return footage;
}

// The rig's cameras after the rigid motion that best maps them onto the
// truth's (the world's gauge): the worst centre and rotation error.
std::pair<double, double> RigError(const Calibration& estimate, const Calibration& truth) {
  const int n = static_cast<int>(truth.cameras.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int c = 0; c < n; ++c) {
    a.col(c) = estimate.cameras[c].CentreInWorld();
    b.col(c) = truth.cameras[c].CentreInWorld();
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, false);
  const Eigen::Matrix3d rotation = t.topLeftCorner<3, 3>();
  double centre = 0, angle = 0;
  for (int c = 0; c < n; ++c) {
    const Eigen::Vector3d moved = rotation * a.col(c) + t.topRightCorner<3, 1>();
    centre = std::max(centre, (moved - b.col(c)).norm());
    const Eigen::Matrix3d r = estimate.cameras[c].rotation_cam_from_world * rotation.transpose();
    angle = std::max(
        angle, Eigen::AngleAxisd(r * truth.cameras[c].rotation_cam_from_world.transpose()).angle());
  }
  return {centre, angle * 180 / M_PI};
}

TEST(RigTest, BundleAdjustmentRecoversTheRig) {
  const Footage footage = MakeFootage(6, 60, 0.2);
  const RigResult result =
      CalibrateRig(footage.names, footage.intrinsics, footage.views, footage.board);
  const auto [centre_m, rotation_deg] = RigError(result.calibration, footage.truth);
  EXPECT_LT(centre_m, 0.003);
  EXPECT_LT(rotation_deg, 0.05);
  EXPECT_LT(result.mean_px, 0.35);  // the noise's mean norm is 0.25 px
  EXPECT_LE(result.mean_px, result.initial_mean_px);
  ASSERT_EQ(result.cameras.size(), 6u);
  for (const CameraError& camera : result.cameras) {
    EXPECT_EQ(camera.verdict.find(camera.camera + ": good:"), 0u) << camera.verdict;
  }
  // The floor from the cameras: up is y, the cameras all 2 m up in the truth,
  // so all at one height here too.
  for (const Camera& camera : result.calibration.cameras) {
    EXPECT_NEAR(camera.CentreInWorld().y(), result.calibration.cameras[0].CentreInWorld().y(),
                0.01);
  }
}

TEST(RigTest, PerturbedIntrinsicsAreRefinedBackWhenAsked) {
  Footage footage = MakeFootage(5, 60, 0.1, 2);
  for (CameraIntrinsics& in : footage.intrinsics) {
    in.fx *= 1.01;
    in.fy *= 0.99;
    in.distortion[0] += 0.01;
  }
  RigOptions options;
  options.refine_intrinsics = true;
  const RigResult result =
      CalibrateRig(footage.names, footage.intrinsics, footage.views, footage.board, options);
  for (std::size_t c = 0; c < footage.truth.cameras.size(); ++c) {
    const CameraIntrinsics& truth = footage.truth.cameras[c].intrinsics;
    const CameraIntrinsics& got = result.calibration.cameras[c].intrinsics;
    EXPECT_NEAR(got.fx, truth.fx, 0.005 * truth.fx);
    EXPECT_NEAR(got.fy, truth.fy, 0.005 * truth.fy);
  }
  const auto [centre_m, rotation_deg] = RigError(result.calibration, footage.truth);
  // With the intrinsics free, small board views leave the principal point
  // (and with it the cameras' rotations, about a degree here) loosely held.
  EXPECT_LT(centre_m, 0.01);
  EXPECT_LT(rotation_deg, 2.0);
  EXPECT_LT(result.mean_px, 0.2);
}

TEST(RigTest, ACameraThatNeverSeesTheBoardIsNamed) {
  Footage footage = MakeFootage(4, 30, 0.1);
  for (BoardView& view : footage.views[2]) {
    view.detection.accepted = false;
    view.detection.reason = "board not found";
  }
  try {
    CalibrateRig(footage.names, footage.intrinsics, footage.views, footage.board);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("camera 'cam2' never sees the board (", 0), 0u)
        << e.what();
  }
}

TEST(RigTest, ACameraThatSeesTheBoardAloneIsNamed) {
  Footage footage = MakeFootage(4, 30, 0.1);
  // cam3 sees the board only in frames no other camera sees.
  for (BoardView& view : footage.views[3]) view.frame_index += 1000;
  try {
    CalibrateRig(footage.names, footage.intrinsics, footage.views, footage.board);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(
        std::string(e.what()).rfind("camera 'cam3' never sees the board together with the rest", 0),
        0u)
        << e.what();
  }
}

TEST(RigTest, TheFloorFrameSetsTheWorld) {
  const Footage footage = MakeFootage(4, 40, 0.0);
  RigOptions options;
  options.floor_frame = footage.views[0].front().frame_index;
  const RigResult result =
      CalibrateRig(footage.names, footage.intrinsics, footage.views, footage.board, options);
  const Eigen::Isometry3d& board = result.world_from_board.at(*options.floor_frame);
  // That board's corners are on y = 0, its face up.
  for (const Eigen::Vector3d& corner : footage.board.corners)
    EXPECT_NEAR((board * corner).y(), 0, 1e-9);
  EXPECT_NEAR((-board.linear().col(2)).y(), 1, 1e-9);
}

}  // namespace
}  // namespace scanimate::calibration
