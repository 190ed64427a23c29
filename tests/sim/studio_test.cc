// The simulated studio end to end: sessions written by WriteSimulatedSession
// and read back through core's SessionReader and calibration file.
#include "scanimate/sim/studio.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/session.h"
#include "scanimate/tracking/bvh.h"
#include "testing/temp_folder.h"

namespace scanimate::sim {
using tracking::BvhMotion;
using tracking::JointName;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::ReadBvh;

namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;

#define SKIP_WITHOUT_OPENGL()                                                 \
  do {                                                                        \
    std::string why;                                                          \
    if (!HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why; \
  } while (0)

// A small, quick rig: the same geometry as the default, fewer pixels.
SimulationOptions SmallRig(int width = 320, int height = 240) {
  SimulationOptions options;
  options.rig.width = width;
  options.rig.height = height;
  options.num_frames = 6;
  return options;
}

const Person& SmallPerformer() {
  static const Person person = [] {
    PersonOptions options;
    options.target_triangles = 20000;
    return GeneratePerson(options);
  }();
  return person;
}

const MotionClip& ShortWalk() {
  static const MotionClip walk = [] {
    WalkOptions options;
    options.duration_s = 10.0;
    options.shape = SmallPerformer().shape;
    return GenerateWalk(options);
  }();
  return walk;
}

fs::path Simulate(const TempFolder& temp, const std::string& name,
                  const SimulationOptions& options) {
  const fs::path folder = temp.path() / name;
  StudioSimulation simulation(SmallPerformer(), ShortWalk(), options);
  WriteSimulatedSession(simulation, folder);
  return folder;
}

TEST(StudioTest, GroundTruthJointsProjectInsideTheSilhouettesOfEveryView) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  SimulationOptions options = SmallRig(640, 480);
  options.num_frames = 60;
  const fs::path folder = temp.path() / "session";
  {
    StudioSimulation simulation(SmallPerformer(), ShortWalk(), options);
    WriteSimulatedSession(simulation, folder);
  }
  const SessionReader session(folder);
  const Calibration calibration = ReadCalibration(session.calibration_file());
  ASSERT_EQ(calibration.cameras.size(), 8u);
  const GroundTruthTable joints = session.ReadGroundTruthTable("joints");
  ASSERT_EQ(joints.rows.size(), 60u);
  int checked = 0;
  for (std::size_t row = 0; row < joints.rows.size(); row += 15) {
    const std::int64_t frame = static_cast<std::int64_t>(joints.rows[row][0]);
    for (int c = 0; c < 8; ++c) {
      const cv::Mat mask = session.ReadGroundTruthMask(c, frame);
      for (int j = 0; j < kNumBones; ++j) {
        const Eigen::Vector3d joint(joints.rows[row][1 + 3 * j], joints.rows[row][2 + 3 * j],
                                    joints.rows[row][3 + 3 * j]);
        Eigen::Vector2d pixel;
        ASSERT_TRUE(calibration.cameras[c].Project(joint, &pixel));
        const int x = static_cast<int>(std::lround(pixel.x())),
                  y = static_cast<int>(std::lround(pixel.y()));
        ASSERT_TRUE(x >= 0 && y >= 0 && x < mask.cols && y < mask.rows)
            << "the default rig keeps the default walk in view";
        EXPECT_EQ(mask.at<uchar>(y, x), 255)
            << JointName(j) << " frame " << frame << " camera " << c;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 4 * 8 * kNumBones);
}

TEST(StudioTest, SessionHoldsFramesPlatesAndTheRetargetInputs) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  const fs::path folder = Simulate(temp, "session", SmallRig());
  const SessionReader session(folder);
  EXPECT_TRUE(session.warnings().empty());
  EXPECT_TRUE(session.info().synthetic);
  EXPECT_EQ(session.info().pixel_format, PixelFormat::kBgr8);
  for (int c = 0; c < session.num_cameras(); ++c) {
    ASSERT_EQ(session.frames(c).size(), 6u);
    const cv::Mat frame = session.ReadFrame(c, 3);
    const cv::Mat plate = session.ReadBackground(c);
    const cv::Mat mask = session.ReadGroundTruthMask(c, 3);
    // The frame differs from the plate where the performer is, and is close
    // to it (noise, soft shadow) elsewhere, away from the body.
    cv::Mat difference;
    cv::absdiff(frame, plate, difference);
    cv::cvtColor(difference, difference, cv::COLOR_BGR2GRAY);
    cv::Mat far_from_body;
    cv::dilate(mask, far_from_body, cv::Mat::ones(41, 41, CV_8U));
    far_from_body = 255 - far_from_body;
    EXPECT_GT(cv::mean(difference, mask)[0], 15.0) << "camera " << c;
    EXPECT_LT(cv::mean(difference, far_from_body)[0], 6.0) << "camera " << c;
    EXPECT_GT(cv::countNonZero(mask), 1000) << "camera " << c;
  }
  // The retarget inputs: template reference + posed templates of the same
  // connectivity, the performer's scan.
  const Mesh reference = ReadMesh(session.GroundTruthPath("template_reference.obj"));
  const PointCache poses = ReadPc2(session.GroundTruthPath("template_poses.pc2"));
  EXPECT_EQ(poses.num_points, reference.V.rows());
  EXPECT_EQ(poses.frames.size(), 6u);
  const Mesh scan = ReadMesh(session.GroundTruthPath("performer_rest.ply"));
  EXPECT_EQ(scan.F.rows(), SmallPerformer().rest_mesh.F.rows());
  EXPECT_EQ(session.ReadGroundTruthTable("poses").columns.size(), 1u + kNumDofs);
}

TEST(StudioTest, DropsAndDisconnectsLeaveGapsInTheTimestamps) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  SimulationOptions options = SmallRig(160, 120);
  options.num_frames = 40;
  options.faults.cameras.resize(8);
  options.faults.cameras[2].drop_probability = 0.3;
  options.faults.cameras[5].disconnect_from_frame = 10;
  options.faults.cameras[5].reconnect_at_frame = 25;
  const SessionReader session(Simulate(temp, "session", options));
  EXPECT_EQ(session.frames(0).size(), 40u);
  EXPECT_LT(session.frames(2).size(), 36u);
  EXPECT_GT(session.frames(2).size(), 15u);
  EXPECT_EQ(session.frames(5).size(), 25u);
  for (std::int64_t k = 0; k < 40; ++k)
    EXPECT_EQ(session.FindFrame(5, k) < 0, k >= 10 && k < 25) << k;
}

TEST(StudioTest, ClockOffsetDriftAndJitterShowInTheTimestamps) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  SimulationOptions options = SmallRig(160, 120);
  options.num_frames = 20;
  options.faults = FaultOptions::RandomClocks(8, 2.0, 100.0, 5);
  options.faults.timestamp_jitter_s = 0.01;
  const SessionReader session(Simulate(temp, "session", options));
  double largest_jitter = 0;
  for (int c = 0; c < 8; ++c) {
    const CameraFaults& f = options.faults.cameras[c];
    for (const FrameStamp& stamp : session.frames(c)) {
      const double t = stamp.frame_index / 25.0;
      EXPECT_NEAR(stamp.device_timestamp_ns * 1e-9,
                  t * (1 + f.clock_drift_ppm * 1e-6) + f.clock_offset_s, 1e-8);
      const double jitter = stamp.host_timestamp_ns * 1e-9 - t - options.faults.transfer_latency_s;
      EXPECT_LE(std::abs(jitter), 0.01 + 1e-9);
      largest_jitter = std::max(largest_jitter, std::abs(jitter));
    }
  }
  EXPECT_GT(largest_jitter, 0.005);
}

TEST(StudioTest, DarkCameraLightingChangeAndFlickerShowInTheFrames) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  SimulationOptions options = SmallRig(160, 120);
  options.num_frames = 12;
  options.faults.cameras.resize(8);
  options.faults.cameras[3].dark_from_frame = 4;
  options.faults.cameras[3].dark_until_frame = 8;
  options.faults.lighting_change_frame = 8;
  options.faults.lighting_change_gain = 0.5;
  const SessionReader session(Simulate(temp, "session", options));
  auto brightness = [&](int camera, std::size_t k) {
    return cv::mean(session.ReadFrame(camera, k))[0];
  };
  for (std::size_t k = 0; k < 12; ++k) {
    if (k >= 4 && k < 8) {
      EXPECT_EQ(brightness(3, k), 0.0) << k;
    } else {
      EXPECT_GT(brightness(3, k), 20.0) << k;
    }
  }
  EXPECT_LT(brightness(0, 9), 0.7 * brightness(0, 2));

  SimulationOptions flicker = SmallRig(160, 120);
  flicker.num_frames = 12;
  flicker.studio.sensor_noise_sigma = 0;
  flicker.faults.flicker_amplitude = 0.3;
  flicker.faults.flicker_hz = 2.0;
  const SessionReader flickering(Simulate(temp, "flicker", flicker));
  double lowest = 1e9, highest = 0;
  for (std::size_t k = 0; k < 12; ++k) {
    const double mean = cv::mean(flickering.ReadFrame(0, k))[0];
    lowest = std::min(lowest, mean);
    highest = std::max(highest, mean);
  }
  EXPECT_GT(highest / lowest, 1.2);
}

TEST(StudioTest, BayerSessionsHoldTheMosaic) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  SimulationOptions options = SmallRig(160, 120);
  options.num_frames = 2;
  options.studio.bayer = true;
  const SessionReader session(Simulate(temp, "session", options));
  EXPECT_EQ(session.info().pixel_format, PixelFormat::kBayerBggr8);
  const cv::Mat raw = session.ReadFrame(0, 1);
  ASSERT_EQ(raw.type(), CV_8UC1);
  cv::Mat colour;
  cv::cvtColor(raw, colour, cv::COLOR_BayerRG2BGR);
  // The floor is lit and textured: the debayered frame has colour, not grey.
  std::vector<cv::Mat> channels;
  cv::split(colour, channels);
  EXPECT_GT(cv::norm(channels[0], channels[2], cv::NORM_L1) / raw.total(), 2.0);
}

// A row of groundtruth/board_poses.csv: frame_index, r00..r22, tx ty tz.
Eigen::Isometry3d WorldFromBoard(const std::vector<double>& row) {
  Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) world_from_board.linear()(i, j) = row[1 + 3 * i + j];
    world_from_board.translation()[i] = row[10 + i];
  }
  return world_from_board;
}

TEST(StudioTest, CalibrationFootageShowsTheBoardWhereTheTrueCalibrationSays) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  CalibrationFootageOptions options;
  options.rig.width = 1280;
  options.rig.height = 960;
  options.num_frames = 16;
  options.close_ups_per_camera = 1;  // each camera's first close-up: top left, 2.9 m, tilted
  options.studio.sensor_noise_sigma = 1.0;
  const fs::path folder = temp.path() / "calibration";
  WriteCalibrationSession(options, folder);
  const SessionReader session(folder);
  EXPECT_FALSE(fs::exists(session.calibration_file()));
  const Calibration truth = ReadCalibration(session.GroundTruthPath("calibration.yaml"));
  const GroundTruthTable poses = session.ReadGroundTruthTable("board_poses");
  const BoardProp board = MakeCharucoBoard(options.charuco);
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(options.charuco.dictionary);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      options.charuco.squares_x, options.charuco.squares_y,
      static_cast<float>(options.charuco.square_length_m),
      static_cast<float>(options.charuco.marker_length_m), dictionary);
  int views_with_board = 0;
  std::vector<double> errors;
  Eigen::Vector2d mean_error = Eigen::Vector2d::Zero();
  for (int c = 0; c < session.num_cameras(); ++c) {
    for (std::size_t k = 0; k < session.frames(c).size(); k += 2) {
      const cv::Mat image = session.ReadFrame(c, k);
      std::vector<int> ids;
      std::vector<std::vector<cv::Point2f>> markers;
      cv::aruco::detectMarkers(image, dictionary, markers, ids);
      if (ids.size() < 4) continue;
      std::vector<cv::Point2f> corners;
      std::vector<int> corner_ids;
      cv::aruco::interpolateCornersCharuco(markers, ids, image, charuco, corners, corner_ids);
      if (corners.size() < 6) continue;
      // OpenCV 4.6's ChArUco interpolation alone is biased by about half a
      // pixel; refined, the corners are where the true calibration says.
      cv::Mat grey;
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
      ++views_with_board;
      const auto& row = poses.rows[k];
      const Eigen::Isometry3d world_from_board = WorldFromBoard(row);
      for (std::size_t i = 0; i < corners.size(); ++i) {
        Eigen::Vector2d pixel;
        ASSERT_TRUE(
            truth.cameras[c].Project(world_from_board * board.corners[corner_ids[i]], &pixel));
        const Eigen::Vector2d error = Eigen::Vector2d(corners[i].x, corners[i].y) - pixel;
        errors.push_back(error.norm());
        mean_error += error;
      }
    }
  }
  EXPECT_GT(views_with_board, 10);
  std::sort(errors.begin(), errors.end());
  ASSERT_FALSE(errors.empty());
  mean_error /= static_cast<double>(errors.size());
  // No systematic offset (a pixel-centre convention slip would show here).
  EXPECT_LT(mean_error.norm(), 0.2) << mean_error.transpose();
  EXPECT_LT(errors[errors.size() / 2], 0.5);  // median corner error, pixels
  EXPECT_LT(errors[errors.size() * 95 / 100], 1.0);
  EXPECT_LT(errors.back(), 4.0);  // a corner seen at a grazing angle
}

TEST(StudioTest, CheckerboardFootageShowsTheBoardWhereTheTrueCalibrationSays) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("studio");
  CalibrationFootageOptions options;
  options.board = CalibrationBoardKind::kCheckerboard;
  options.rig.width = 1280;
  options.rig.height = 960;
  options.num_frames = 6;
  options.close_ups_per_camera = 0;  // the volume path only (the ChArUco test has close-ups)
  options.studio.sensor_noise_sigma = 1.0;
  const fs::path folder = temp.path() / "calibration";
  WriteCalibrationSession(options, folder);
  const SessionReader session(folder);
  const Calibration truth = ReadCalibration(session.GroundTruthPath("calibration.yaml"));
  const GroundTruthTable poses = session.ReadGroundTruthTable("board_poses");
  const BoardProp board = MakeCheckerboard(options.checkerboard);
  const cv::Size inner(options.checkerboard.squares_x - 1, options.checkerboard.squares_y - 1);
  int views_with_board = 0;
  double worst = 0;
  Eigen::Vector2d mean_error = Eigen::Vector2d::Zero();
  for (int c = 0; c < session.num_cameras(); ++c) {
    for (std::size_t k = 0; k < session.frames(c).size(); ++k) {
      cv::Mat grey;
      cv::cvtColor(session.ReadFrame(c, k), grey, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> corners;
      if (!cv::findChessboardCorners(grey, inner, corners,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
                                         cv::CALIB_CB_FAST_CHECK)) {
        continue;
      }
      cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
      ++views_with_board;
      const auto& row = poses.rows[k];
      const Eigen::Isometry3d world_from_board = WorldFromBoard(row);
      // The detector may report the grid from either end: compare with the
      // nearer of the two orders.
      double forward = 0, backward = 0;
      Eigen::Vector2d forward_sum = Eigen::Vector2d::Zero(), backward_sum = Eigen::Vector2d::Zero();
      for (std::size_t i = 0; i < corners.size(); ++i) {
        Eigen::Vector2d a, b;
        ASSERT_TRUE(truth.cameras[c].Project(world_from_board * board.corners[i], &a));
        ASSERT_TRUE(
            truth.cameras[c].Project(world_from_board * board.corners[corners.size() - 1 - i], &b));
        const Eigen::Vector2d found(corners[i].x, corners[i].y);
        forward = std::max(forward, (a - found).norm());
        backward = std::max(backward, (b - found).norm());
        forward_sum += found - a;
        backward_sum += found - b;
      }
      worst = std::max(worst, std::min(forward, backward));
      mean_error +=
          (forward < backward ? forward_sum : backward_sum) / static_cast<double>(corners.size());
    }
  }
  EXPECT_GT(views_with_board, 4);
  EXPECT_LT(worst, 1.5);
  mean_error /= views_with_board;
  EXPECT_LT(mean_error.norm(), 0.2) << mean_error.transpose();
}

TEST(StudioTest, ACmuClipDrivesThePerformerInsideItsSilhouettes) {
  SKIP_WITHOUT_OPENGL();
  const fs::path clip = fs::path(SCANIMATE_SHARED_DATA) / "mocap" / "12_03_walk.bvh";
  if (!fs::exists(clip)) GTEST_SKIP() << "shared data absent: " << clip;
  const BvhMotion bvh = ReadBvh(clip);
  BvhImportOptions import;
  import.shape = SmallPerformer().shape;
  const MotionClip motion = ImportBvh(bvh, DetectBvhMapping(bvh), import);
  SimulationOptions options = SmallRig(640, 480);
  options.num_frames = 25;
  StudioSimulation simulation(SmallPerformer(), motion, options);
  SimulatedFrameSet set;
  int in_view = 0, checked = 0;
  for (std::int64_t k = 0; k < 25; k += 8) {
    simulation.RenderFrameSet(k, &set);
    const auto joints = simulation.skeleton().JointPositions(set.pose);
    for (int c = 0; c < 8; ++c) {
      // Skinning bends a real clip's ankles harder than the generated walk
      // does: the joint may sit at the skin, so allow 2 pixels (1 cm here).
      cv::Mat mask;
      cv::dilate(set.cameras[c].silhouette, mask,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
      for (int j = 0; j < kNumBones; ++j) {
        Eigen::Vector2d pixel;
        ++checked;
        if (!simulation.calibration().cameras[c].Project(joints[j], &pixel)) continue;
        const int x = static_cast<int>(std::lround(pixel.x())),
                  y = static_cast<int>(std::lround(pixel.y()));
        if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows) continue;
        ++in_view;
        EXPECT_EQ(mask.at<uchar>(y, x), 255) << JointName(j) << " frame " << k << " camera " << c;
      }
    }
  }
  EXPECT_GT(in_view, checked * 3 / 4);
}

}  // namespace
}  // namespace scanimate::sim
