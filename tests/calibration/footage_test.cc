// The simulator's calibration footage (8 cameras, sensor noise) calibrated
// end to end and scored against the true calibration it kept aside: a short
// clip of small images, cheap enough for CI.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "scanimate/calibration/check.h"
#include "scanimate/calibration/report.h"
#include "scanimate/core/error.h"
#include "scanimate/core/session.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/studio.h"
#include "testing/temp_folder.h"

namespace scanimate::calibration {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;

struct RigScore {
  double centre_mm = 0, rotation_deg = 0, focal_pct = 0;
};

RigScore Score(const Calibration& estimate, const Calibration& truth) {
  const int n = static_cast<int>(truth.cameras.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int c = 0; c < n; ++c) {
    a.col(c) = estimate.cameras[c].CentreInWorld();
    b.col(c) = truth.cameras[c].CentreInWorld();
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, false);  // no scale: metres are the board's
  const Eigen::Matrix3d rotation = t.topLeftCorner<3, 3>();
  RigScore score;
  for (int c = 0; c < n; ++c) {
    const Eigen::Vector3d moved = rotation * a.col(c) + t.topRightCorner<3, 1>();
    score.centre_mm = std::max(score.centre_mm, 1000 * (moved - b.col(c)).norm());
    const Eigen::Matrix3d r = estimate.cameras[c].rotation_cam_from_world * rotation.transpose();
    score.rotation_deg = std::max(
        score.rotation_deg,
        Eigen::AngleAxisd(r * truth.cameras[c].rotation_cam_from_world.transpose()).angle() * 180 /
            M_PI);
    const double fx = truth.cameras[c].intrinsics.fx;
    score.focal_pct =
        std::max(score.focal_pct, 100 * std::abs(estimate.cameras[c].intrinsics.fx - fx) / fx);
  }
  return score;
}

class FootageTest : public ::testing::TestWithParam<sim::CalibrationBoardKind> {};

TEST_P(FootageTest, CalibratesWithinTheIssuesThresholdsAndTheCheckFindsAMovedCamera) {
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why;
  TempFolder temp("calibration_footage");
  sim::CalibrationFootageOptions footage;
  footage.board = GetParam();
  footage.num_frames = 36;
  footage.studio.sensor_noise_sigma = 1.0;
  const fs::path session = temp / "session";
  sim::WriteCalibrationSession(footage, session);
  const SessionReader reader(session);
  const Calibration truth = ReadCalibration(reader.GroundTruthPath("calibration.yaml"));
  const BoardSpec board = ReadBoardJson(reader.GroundTruthPath("board.json"));
  SessionCalibrationOptions options;
  options.rig.refine_intrinsics = true;
  const SessionCalibration result = CalibrateSession(session, board, options);
  const RigScore score = Score(result.rig.calibration, truth);
  std::printf(
      "reprojection %.3f px, centres within %.2f mm, rotations within %.4f deg, focal "
      "within %.3f %%\n",
      result.rig.mean_px, score.centre_mm, score.rotation_deg, score.focal_pct);
  // The issue's thresholds. With the close-ups of each camera this clip
  // reached 0.099 px, 2.76 mm, 0.083 deg and 0.23 %; without them 34 mm,
  // 1.0 deg and 1.3 % (docs/calibration.md, "Accuracy").
  EXPECT_LT(result.rig.mean_px, 0.3);
  EXPECT_LT(score.centre_mm, 5.0);
  EXPECT_LT(score.rotation_deg, 0.1);
  EXPECT_LT(score.focal_pct, 0.5);

  // The check: the true calibration holds for every camera; with cam3
  // turned by half a degree and cam6 moved by 3 cm, those two have moved.
  auto drift_of = [&](const Calibration& stored) {
    DriftCheck check(stored, board);
    for (std::int64_t frame = 0; frame < footage.frame_sets(); ++frame) {
      for (int c = 0; c < reader.num_cameras(); ++c) {
        for (const BoardView& view : result.views[static_cast<std::size_t>(c)]) {
          if (view.frame_index == frame) check.Add(c, frame, view);
        }
      }
    }
    return check.Result();
  };
  for (const CameraDrift& camera : drift_of(truth)) {
    EXPECT_FALSE(camera.moved) << camera.verdict;
    EXPECT_GE(camera.views, 10) << camera.verdict;
    EXPECT_LT(camera.median_px, 1.0) << camera.verdict;
  }
  Calibration bumped = truth;
  // Turned about its own centre: cam_from_world is followed by the turn.
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  bumped.cameras[3].rotation_cam_from_world = turn * truth.cameras[3].rotation_cam_from_world;
  bumped.cameras[3].translation_cam_from_world = turn * truth.cameras[3].translation_cam_from_world;
  bumped.cameras[6].translation_cam_from_world += Eigen::Vector3d(0.03, 0, 0);
  for (const CameraDrift& camera : drift_of(bumped)) {
    const bool was_moved = camera.camera == "cam3" || camera.camera == "cam6";
    EXPECT_EQ(camera.moved, was_moved) << camera.verdict;
    EXPECT_NE(camera.verdict.find(was_moved ? ": moved: " : ": ok: "), std::string::npos)
        << camera.verdict;
  }
  // The report names every camera with a verdict, and draws its PNGs.
  WriteReport(temp / "report", result);
  for (const std::string& name : result.names) {
    EXPECT_TRUE(fs::exists(temp / "report" / ("coverage_" + name + ".png"))) << name;
  }
  EXPECT_TRUE(fs::exists(temp / "report" / "layout.png"));
  const std::vector<std::string> lines = ReportLines(result);
  for (const std::string& name : result.names) {
    EXPECT_TRUE(std::any_of(lines.begin(), lines.end(), [&](const std::string& line) {
      return line.rfind(name + ": ", 0) == 0;
    })) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Boards, FootageTest,
                         ::testing::Values(sim::CalibrationBoardKind::kCharuco),
                         [](const auto& info) {
                           return info.param == sim::CalibrationBoardKind::kCharuco
                                      ? "Charuco"
                                      : "Checkerboard";
                         });

}  // namespace
}  // namespace scanimate::calibration
