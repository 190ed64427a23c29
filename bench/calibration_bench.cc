// Calibration accuracy (issue 13): the simulator's board footage (8 cameras,
// sensor noise, a ChArUco board and a checkerboard) calibrated end to end
// and scored against the true calibration it kept aside; the real Pose2Sim
// demo images' intrinsics compared with their stored Qualisys calibration.
// Prints figures and, as the last line, one JSON object. Never fails on
// accuracy or time.
//
//   bench_calibration [--quick] [--frames N] [--width W --height H] [--no-sim] [--no-real]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Geometry>

#include "bench_cli.h"
#include "scanimate/calibration/board.h"
#include "scanimate/calibration/formats.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/calibration/report.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/studio.h"

namespace scanimate::calibration {
namespace {

namespace fs = std::filesystem;

struct BenchOptions {
  std::int64_t frames = 120;
  int width = 1280;
  int height = 960;
  bool sim = true;
  bool real = true;
  std::string board = "both";  // or charuco, checkerboard
  int close_ups = sim::CalibrationFootageOptions{}.close_ups_per_camera;
};

struct RigScore {
  double reproj_px = NAN, centre_mm = NAN, rotation_deg = NAN, focal_pct = NAN;
};

RigScore Score(const SessionCalibration& result, const Calibration& truth) {
  const Calibration& estimate = result.rig.calibration;
  const int n = static_cast<int>(truth.cameras.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int c = 0; c < n; ++c) {
    a.col(c) = estimate.cameras[c].CentreInWorld();
    b.col(c) = truth.cameras[c].CentreInWorld();
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, false);  // rigid: the metres are the board's
  const Eigen::Matrix3d rotation = t.topLeftCorner<3, 3>();
  RigScore score{result.rig.mean_px, 0, 0, 0};
  for (int c = 0; c < n; ++c) {
    const Eigen::Vector3d moved = rotation * a.col(c) + t.topRightCorner<3, 1>();
    score.centre_mm = std::max(score.centre_mm, 1000 * (moved - b.col(c)).norm());
    const Eigen::Matrix3d r = estimate.cameras[c].rotation_cam_from_world * rotation.transpose();
    score.rotation_deg = std::max(
        score.rotation_deg,
        Eigen::AngleAxisd(r * truth.cameras[c].rotation_cam_from_world.transpose()).angle() * 180 /
            M_PI);
    for (double pair : {estimate.cameras[c].intrinsics.fx / truth.cameras[c].intrinsics.fx,
                        estimate.cameras[c].intrinsics.fy / truth.cameras[c].intrinsics.fy}) {
      score.focal_pct = std::max(score.focal_pct, 100 * std::abs(pair - 1));
    }
  }
  return score;
}

RigScore SimCase(const BenchOptions& o, sim::CalibrationBoardKind kind, const fs::path& folder) {
  const char* name = kind == sim::CalibrationBoardKind::kCharuco ? "charuco" : "checkerboard";
  sim::CalibrationFootageOptions footage;
  footage.board = kind;
  footage.num_frames = o.frames;
  footage.close_ups_per_camera = o.close_ups;
  footage.rig.width = o.width;
  footage.rig.height = o.height;
  footage.studio.sensor_noise_sigma = 2.0;
  const fs::path session = folder / name;
  fs::remove_all(session);
  const auto start = std::chrono::steady_clock::now();
  sim::WriteCalibrationSession(footage, session);
  const auto rendered = std::chrono::steady_clock::now();
  const SessionReader reader(session);
  const Calibration truth = ReadCalibration(reader.GroundTruthPath("calibration.yaml"));
  const BoardSpec board = ReadBoardJson(reader.GroundTruthPath("board.json"));
  SessionCalibrationOptions options;
  options.rig.refine_intrinsics = true;
  SessionCalibration result;
  try {
    result = CalibrateSession(session, board, options);
  } catch (const InputError& e) {
    std::printf("sim %s: failed: %s\n", name, e.what());
    fs::remove_all(session);
    return {};
  }
  const auto done = std::chrono::steady_clock::now();
  for (const std::string& line : ReportLines(result))
    std::printf("sim %s: %s\n", name, line.c_str());
  const RigScore score = Score(result, truth);
  std::printf(
      "sim %s: %d cameras %dx%d, %lld frames and %d close-ups per camera, noise sigma %.1f: "
      "reprojection %.3f px mean, centres "
      "within %.2f mm, "
      "rotations within %.4f deg, focal within %.3f %% (render %.1f s, calibrate %.1f s wall)\n",
      name, footage.rig.num_cameras, o.width, o.height, static_cast<long long>(o.frames),
      o.close_ups, footage.studio.sensor_noise_sigma, score.reproj_px, score.centre_mm,
      score.rotation_deg, score.focal_pct, std::chrono::duration<double>(rendered - start).count(),
      std::chrono::duration<double>(done - rendered).count());
  fs::remove_all(session);
  return score;
}

struct RealScore {
  double reproj_px = NAN, focal_pct = NAN;
};

RealScore RealCase() {
  const fs::path demo = fs::path(SCANIMATE_SHARED_DATA) / "calibration" / "pose2sim_demo";
  if (!fs::exists(demo / "Calib.qca.txt")) {
    std::printf("real: skipped: %s absent\n", demo.string().c_str());
    return {};
  }
  const Calibration stored =
      ImportCalibration(demo / "Calib.qca.txt", CalibrationFormat::kQualisys);
  const BoardSpec board = MakeCheckerboardSpec(4, 7, 0.060);
  DetectionOptions detection;
  detection.refuse_ambiguous = false;
  RealScore score{0, 0};
  double reproj_sum = 0;
  for (const Camera& reference : stored.cameras) {
    const fs::path folder = demo / "intrinsics" / ("int_" + reference.name + "_img");
    std::vector<fs::path> files;
    for (const fs::directory_entry& entry : fs::directory_iterator(folder))
      files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    std::vector<BoardView> views;
    cv::Size size;
    for (const fs::path& file : files) {
      const cv::Mat image = ReadImageFile(file, ImageColour::kGrey);
      size = image.size();
      BoardView view;
      view.label = file.filename().string();
      view.detection = DetectBoard(image, board, detection);
      std::printf("real %s: %s: %s (edges %.1f px)\n", reference.name.c_str(), view.label.c_str(),
                  view.detection.accepted ? "accepted" : view.detection.reason.c_str(),
                  view.detection.edge_width_px);
      views.push_back(view);
    }
    IntrinsicsOptions fit;
    fit.fit_k3 = false;  // 7 views of a small board: k3 is not determined (the stored one is 0)
    const IntrinsicsResult result = CalibrateIntrinsics(reference.name, size, views, board, fit);
    const CameraIntrinsics& in = result.intrinsics;
    const CameraIntrinsics& q = reference.intrinsics;
    const double dfx = 100 * (in.fx / q.fx - 1), dfy = 100 * (in.fy / q.fy - 1);
    std::printf(
        "real %s: %zu views, rms %.3f px (mean %.3f, p95 %.3f); fx %.1f fy %.1f cx %.1f cy %.1f k1 "
        "%.4f k2 %.4f | "
        "Qualisys fx %.1f fy %.1f cx %.1f cy %.1f k1 %.4f k2 %.4f | focal %+.2f %% %+.2f %%, "
        "principal point "
        "%+.1f %+.1f px\n",
        reference.name.c_str(), result.used.size(), result.rms_px, result.mean_px, result.p95_px,
        in.fx, in.fy, in.cx, in.cy, in.distortion[0], in.distortion[1], q.fx, q.fy, q.cx, q.cy,
        q.distortion[0], q.distortion[1], dfx, dfy, in.cx - q.cx, in.cy - q.cy);
    score.focal_pct = std::max({score.focal_pct, std::abs(dfx), std::abs(dfy)});
    reproj_sum += result.mean_px;
  }
  score.reproj_px = reproj_sum / static_cast<double>(stored.cameras.size());
  return score;
}

int Run(const BenchOptions& o) {
  RigScore sim;
  if (o.sim) {
    std::string why;
    if (!sim::HeadlessOpenGlAvailable(&why)) {
      std::printf("sim: skipped: headless OpenGL unavailable: %s\n", why.c_str());
    } else {
      const fs::path folder =
          fs::temp_directory_path() / ("scanimate_bench_calibration_" + std::to_string(::getpid()));
      fs::create_directories(folder);
      std::vector<RigScore> scores;
      if (o.board != "checkerboard")
        scores.push_back(SimCase(o, sim::CalibrationBoardKind::kCharuco, folder));
      if (o.board != "charuco")
        scores.push_back(SimCase(o, sim::CalibrationBoardKind::kCheckerboard, folder));
      fs::remove_all(folder);
      // The worse of the boards (NaN, a failed case, wins).
      sim = {0, 0, 0, 0};
      for (const RigScore& s : scores) {
        sim.reproj_px = std::isnan(s.reproj_px) ? NAN : std::max(sim.reproj_px, s.reproj_px);
        sim.centre_mm = std::isnan(s.centre_mm) ? NAN : std::max(sim.centre_mm, s.centre_mm);
        sim.rotation_deg =
            std::isnan(s.rotation_deg) ? NAN : std::max(sim.rotation_deg, s.rotation_deg);
        sim.focal_pct = std::isnan(s.focal_pct) ? NAN : std::max(sim.focal_pct, s.focal_pct);
      }
      std::printf("sim: worse of the boards: focal within %.3f %%\n", sim.focal_pct);
    }
  }
  RealScore real;
  if (o.real) real = RealCase();
  using bench::JsonNumber;
  std::printf(
      "{\"sim_reproj_px\": %s, \"sim_center_err_mm\": %s, \"sim_rot_err_deg\": %s, "
      "\"real_reproj_px\": %s, "
      "\"real_focal_diff_pct\": %s}\n",
      JsonNumber(sim.reproj_px, "%.4f").c_str(), JsonNumber(sim.centre_mm, "%.3f").c_str(),
      JsonNumber(sim.rotation_deg, "%.4f").c_str(), JsonNumber(real.reproj_px, "%.4f").c_str(),
      JsonNumber(real.focal_pct, "%.3f").c_str());
  return 0;
}

}  // namespace
}  // namespace scanimate::calibration

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::calibration::BenchOptions o;
  bool quick = false, no_sim = false, no_real = false;
  CLI::App cli(
      "Calibration accuracy: simulated footage against its truth, the Pose2Sim demo against "
      "Qualisys",
      "bench_calibration");
  cli.add_flag("--quick", quick, "20 frames of 640x480 (the smoke test)");
  cli.add_option("--frames", o.frames, "Frames of board footage per board")
      ->check(BoundedCount(4, 100000));
  cli.add_option("--width", o.width, "Image width")->check(BoundedCount(320, 1920));
  cli.add_option("--height", o.height, "Image height")->check(BoundedCount(240, 1200));
  cli.add_option("--board", o.board, "The simulated footage's board")
      ->check(CLI::IsMember({"both", "charuco", "checkerboard"}))
      ->capture_default_str();
  cli.add_option("--close-ups", o.close_ups, "Close-ups of the board per camera (simulated)")
      ->check(BoundedCount(0, 100))
      ->capture_default_str();
  cli.add_flag("--no-sim", no_sim, "Leave out the simulated footage");
  cli.add_flag("--no-real", no_real, "Leave out the Pose2Sim demo");
  return ParseAndRun(cli, argc, argv, [&] {
    if (quick) {
      o.frames = 20;
      o.width = 640;
      o.height = 480;
    }
    o.sim = !no_sim;
    o.real = !no_real;
    return scanimate::calibration::Run(o);
  });
}
