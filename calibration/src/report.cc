#include "scanimate/calibration/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "file_text.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"

namespace fs = std::filesystem;

namespace scanimate::calibration {
namespace {

cv::Mat GreyFrame(const cv::Mat& image, PixelFormat format) {
  cv::Mat grey;
  switch (format) {
    case PixelFormat::kBgr8:
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      break;
    case PixelFormat::kMono8:
      grey = image;
      break;
    case PixelFormat::kBayerBggr8:
      cv::cvtColor(image, grey, cv::COLOR_BayerRG2GRAY);
      break;
  }
  return grey;
}

std::string Fixed(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, value);
  return text;
}

}  // namespace

bool SessionCalibrationOptions::IsValid(std::string* why) const {
  if (!detection.IsValid(why) || !intrinsics.IsValid(why) || !rig.IsValid(why)) return false;
  if (frame_step < 1 || max_frames < 0 || max_intrinsic_views < intrinsics.min_views) {
    if (why) {
      *why =
          "SessionCalibrationOptions: frame_step must be positive, max_frames not negative, "
          "max_intrinsic_views at least min_views";
    }
    return false;
  }
  return true;
}

std::vector<std::vector<BoardView>> DetectSessionBoards(const SessionReader& reader,
                                                        const BoardSpec& board,
                                                        const SessionCalibrationOptions& options,
                                                        Progress* progress) {
  std::vector<std::vector<BoardView>> views(static_cast<std::size_t>(reader.num_cameras()));
  for (int c = 0; c < reader.num_cameras(); ++c) {
    const std::vector<FrameStamp>& frames = reader.frames(c);
    std::int64_t looked = 0;
    for (std::size_t k = 0; k < frames.size(); k += static_cast<std::size_t>(options.frame_step)) {
      if (options.max_frames > 0 && looked >= options.max_frames) break;
      ++looked;
      BoardView view;
      view.frame_index = frames[k].frame_index;
      view.label = reader.info().cameras[c] + " frame " + std::to_string(frames[k].frame_index);
      view.detection = DetectBoard(GreyFrame(reader.ReadFrame(c, k), reader.info().pixel_format),
                                   board, options.detection);
      views[c].push_back(std::move(view));
      if (progress) progress->Advance();
    }
  }
  return views;
}

SessionCalibration CalibrateSession(const fs::path& session, const BoardSpec& board,
                                    const SessionCalibrationOptions& options, Progress* progress) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (!board.IsValid(&why)) throw InputError(why);
  const SessionReader reader(session);
  SessionCalibration out;
  const int n = reader.num_cameras();
  out.names = reader.info().cameras;
  out.views = DetectSessionBoards(reader, board, options, progress);
  out.intrinsic_views.resize(n);
  const cv::Size size(reader.info().width, reader.info().height);
  for (int c = 0; c < n; ++c) {
    // The views that cover the image best; refused ones stay listed.
    std::vector<bool> chosen(out.views[c].size(), false);
    for (std::size_t v : ChooseIntrinsicViews(
             out.views[c], size, static_cast<std::size_t>(options.max_intrinsic_views)))
      chosen[v] = true;
    for (std::size_t v = 0; v < out.views[c].size(); ++v) {
      if (chosen[v] || !out.views[c][v].detection.accepted) {
        out.intrinsic_views[c].push_back(out.views[c][v]);
      }
    }
    out.intrinsics.push_back(
        CalibrateIntrinsics(out.names[c], size, out.intrinsic_views[c], board, options.intrinsics));
    spdlog::info("calibrate: {}: {} views, rms {:.3f} px, fx {:.2f} fy {:.2f}", out.names[c],
                 out.intrinsics.back().used.size(), out.intrinsics.back().rms_px,
                 out.intrinsics.back().intrinsics.fx, out.intrinsics.back().intrinsics.fy);
  }
  std::vector<CameraIntrinsics> intrinsics;
  for (const IntrinsicsResult& r : out.intrinsics) intrinsics.push_back(r.intrinsics);
  out.rig = CalibrateRig(out.names, intrinsics, out.views, board, options.rig);
  return out;
}

std::vector<std::string> ReportLines(const SessionCalibration& calibration) {
  std::vector<std::string> lines;
  const RigResult& rig = calibration.rig;
  lines.push_back("rig: " + std::to_string(calibration.names.size()) + " cameras, " +
                  std::to_string(rig.world_from_board.size()) + " board poses; reprojection " +
                  Fixed(rig.mean_px, 3) + " px mean, " + Fixed(rig.p95_px, 3) +
                  " px p95 (first guess " + Fixed(rig.initial_mean_px, 3) + " px)");
  lines.push_back("floor: " + rig.floor);
  lines.push_back("solver: " + rig.solver);
  for (std::size_t c = 0; c < calibration.names.size(); ++c) {
    const IntrinsicsResult& in = calibration.intrinsics[c];
    std::size_t refused = 0;
    for (const BoardView& view : calibration.views[c]) refused += view.detection.accepted ? 0 : 1;
    lines.push_back(rig.cameras[c].verdict);
    lines.push_back("  intrinsics: fx " + Fixed(in.intrinsics.fx, 2) + " fy " +
                    Fixed(in.intrinsics.fy, 2) + " cx " + Fixed(in.intrinsics.cx, 2) + " cy " +
                    Fixed(in.intrinsics.cy, 2) + ", rms " + Fixed(in.rms_px, 3) + " px over " +
                    std::to_string(in.used.size()) + " views; " + std::to_string(refused) + " of " +
                    std::to_string(calibration.views[c].size()) + " frames refused; coverage " +
                    std::to_string(in.covered_cells) + "/" + std::to_string(in.coverage_cells) +
                    " cells" +
                    (in.empty_regions.empty() ? "" : " (no corners: " + in.empty_regions + ")"));
  }
  for (const ViewReprojection& view : rig.views) {
    if (view.outlier) {
      lines.push_back("outlier view: " + view.camera + " frame " +
                      std::to_string(view.frame_index) + ": " + Fixed(view.mean_px, 2) +
                      " px mean, " + Fixed(view.p95_px, 2) + " px p95");
    }
  }
  for (std::size_t c = 0; c < calibration.names.size(); ++c) {
    std::map<std::string, int> reasons;
    for (const BoardView& view : calibration.views[c]) {
      if (!view.detection.accepted)
        ++reasons[view.detection.reason.substr(0, view.detection.reason.find(':'))];
    }
    for (const auto& [reason, count] : reasons) {
      lines.push_back("refused: " + calibration.names[c] + ": " + std::to_string(count) + " x " +
                      reason);
    }
  }
  return lines;
}

void WriteLayoutPng(const fs::path& file, const RigResult& rig) {
  const int side = 640;
  double extent = 0.5;
  for (const Camera& camera : rig.calibration.cameras) {
    const Eigen::Vector3d c = camera.CentreInWorld();
    extent = std::max({extent, std::abs(c.x()), std::abs(c.z())});
  }
  const double scale = 0.45 * side / extent;
  auto to_pixel = [&](const Eigen::Vector3d& world) {
    return cv::Point(static_cast<int>(side / 2.0 + world.x() * scale),
                     static_cast<int>(side / 2.0 + world.z() * scale));
  };
  cv::Mat canvas(side, side, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::line(canvas, cv::Point(side / 2, 0), cv::Point(side / 2, side), cv::Scalar(220, 220, 220));
  cv::line(canvas, cv::Point(0, side / 2), cv::Point(side, side / 2), cv::Scalar(220, 220, 220));
  for (const auto& [frame, pose] : rig.world_from_board) {
    cv::circle(canvas, to_pixel(pose.translation()), 2, cv::Scalar(170, 170, 170), cv::FILLED);
  }
  for (std::size_t c = 0; c < rig.calibration.cameras.size(); ++c) {
    const Camera& camera = rig.calibration.cameras[c];
    const Eigen::Vector3d centre = camera.CentreInWorld();
    const Eigen::Vector3d forward = camera.rotation_cam_from_world.row(2).transpose();
    const bool good = rig.cameras[c].verdict.find(": good") != std::string::npos;
    const cv::Scalar colour = good ? cv::Scalar(60, 140, 40) : cv::Scalar(40, 40, 200);
    cv::arrowedLine(canvas, to_pixel(centre), to_pixel(centre + 0.5 * extent * forward), colour, 2,
                    cv::LINE_AA, 0, 0.2);
    cv::circle(canvas, to_pixel(centre), 5, colour, cv::FILLED);
    // The name beside the camera, kept inside the picture.
    int baseline = 0;
    const cv::Size text =
        cv::getTextSize(camera.name, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline);
    cv::Point at = to_pixel(centre) + cv::Point(8, -8);
    at.x = std::clamp(at.x, 2, side - text.width - 2);
    at.y = std::clamp(at.y, text.height + 2, side - baseline - 2);
    cv::putText(canvas, camera.name, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  cv::putText(canvas, "from above: x right, z down the page; 1 m = " + Fixed(scale, 0) + " px",
              cv::Point(6, side - 10), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  WriteImageFile(file, canvas);
}

void WriteReport(const fs::path& folder, const SessionCalibration& calibration) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw InputError(folder.string() + ": cannot create: " + ec.message());
  std::string text;
  for (const std::string& line : ReportLines(calibration)) text += line + "\n";
  internal::WriteFileAtomically(folder / "report.txt", text);
  nlohmann::json json;
  json["mean_px"] = calibration.rig.mean_px;
  json["p95_px"] = calibration.rig.p95_px;
  json["initial_mean_px"] = calibration.rig.initial_mean_px;
  json["floor"] = calibration.rig.floor;
  for (std::size_t c = 0; c < calibration.names.size(); ++c) {
    const CameraError& e = calibration.rig.cameras[c];
    const IntrinsicsResult& in = calibration.intrinsics[c];
    json["cameras"].push_back({{"name", e.camera},
                               {"views", e.views},
                               {"mean_px", e.mean_px},
                               {"p95_px", e.p95_px},
                               {"verdict", e.verdict},
                               {"intrinsics_rms_px", in.rms_px},
                               {"covered_cells", in.covered_cells},
                               {"coverage_cells", in.coverage_cells}});
    WriteCoveragePng(folder / ("coverage_" + e.camera + ".png"),
                     cv::Size(in.intrinsics.width, in.intrinsics.height),
                     calibration.intrinsic_views[c], in);
  }
  for (const ViewReprojection& view : calibration.rig.views) {
    json["views"].push_back({{"camera", view.camera},
                             {"frame_index", view.frame_index},
                             {"mean_px", view.mean_px},
                             {"p95_px", view.p95_px},
                             {"outlier", view.outlier}});
  }
  internal::WriteFileAtomically(folder / "report.json", json.dump(1) + "\n");
  WriteLayoutPng(folder / "layout.png", calibration.rig);
}

}  // namespace scanimate::calibration
