#include "scanimate/calibration/live.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "scanimate/core/error.h"

namespace scanimate::calibration {

bool LiveOptions::IsValid(std::string* why) const {
  if (!detection.IsValid(why) || !check.IsValid(why)) return false;
  if (detect_every < 1 || !(min_move >= 0) || max_intrinsic_views < 4) {
    if (why) {
      *why =
          "LiveOptions: detect_every must be positive, min_move not negative, "
          "max_intrinsic_views at least 4";
    }
    return false;
  }
  return true;
}

LiveCalibration::LiveCalibration(BoardSpec board, std::optional<Calibration> stored,
                                 LiveOptions options)
    : board_(std::move(board)), stored_(std::move(stored)), options_(options) {
  std::string why;
  if (!options_.IsValid(&why) || !board_.IsValid(&why)) throw InputError(why);
  if (stored_) drift_.emplace(*stored_, board_, options_.check);
}

LiveCalibration::Camera& LiveCalibration::At(int camera) {
  auto [it, added] = cameras_.try_emplace(camera);
  if (added) {
    const bool named = stored_ && camera < static_cast<int>(stored_->cameras.size());
    it->second.state.camera = named ? stored_->cameras[static_cast<std::size_t>(camera)].name
                                    : "cam" + std::to_string(camera);
  }
  return it->second;
}

void LiveCalibration::AddPreview(int camera, std::int64_t frame, const cv::Mat& preview,
                                 cv::Size full_size) {
  if (camera < 0 || preview.empty() || full_size.area() == 0) return;
  Camera& cam = At(camera);
  cam.full_size = full_size;
  ++cam.state.previews;
  if (frame % options_.detect_every != 0) return;
  ++cam.state.looked;
  cv::Mat grey = preview;
  if (preview.channels() == 3) cv::cvtColor(preview, grey, cv::COLOR_BGR2GRAY);
  BoardView view;
  view.frame_index = frame;
  view.label = cam.state.camera + " frame " + std::to_string(frame);
  view.detection = DetectBoard(grey, board_, options_.detection);
  if (!view.detection.accepted) {
    cam.state.last_refusal = view.detection.reason;
    return;
  }
  cam.state.last_refusal.clear();
  ++cam.state.accepted;
  // Pixel centres at integers (OpenCV's convention) in both images.
  const double sx = static_cast<double>(full_size.width) / grey.cols;
  const double sy = static_cast<double>(full_size.height) / grey.rows;
  for (Eigen::Vector2d& p : view.detection.pixels)
    p = Eigen::Vector2d((p.x() + 0.5) * sx - 0.5, (p.y() + 0.5) * sy - 0.5);
  if (drift_ && camera < drift_->num_cameras()) drift_->Add(camera, frame, view);
  // Keep it for the intrinsics only when the board has moved since the
  // last kept view: a board held still adds nothing.
  if (!cam.views.empty()) {
    const BoardView& last = cam.views.back();
    double moved = 1e300;
    if (last.detection.ids == view.detection.ids) {
      moved = 0;
      for (std::size_t k = 0; k < view.detection.pixels.size(); ++k)
        moved += (view.detection.pixels[k] - last.detection.pixels[k]).norm();
      moved /= static_cast<double>(view.detection.pixels.size());
    }
    if (moved < options_.min_move * std::hypot(full_size.width, full_size.height)) return;
  }
  cam.views.push_back(std::move(view));
  cam.refit = true;
  // A board waved for long adds views without end: keep those that cover
  // the image best once there are four times as many as a fit takes.
  const auto most = static_cast<std::size_t>(options_.max_intrinsic_views);
  if (cam.views.size() > 4 * most) {
    std::vector<BoardView> kept;
    for (std::size_t v : ChooseIntrinsicViews(cam.views, full_size, 2 * most))
      kept.push_back(std::move(cam.views[v]));
    cam.views = std::move(kept);
  }
}

std::vector<LiveCameraState> LiveCalibration::Update() {
  std::vector<CameraDrift> drifts;
  if (drift_) drifts = drift_->Result();
  std::vector<LiveCameraState> out;
  for (auto& [index, cam] : cameras_) {
    cam.state.views = static_cast<int>(cam.views.size());
    if (cam.refit && cam.views.size() >= 4) {
      cam.refit = false;
      std::vector<BoardView> chosen;
      for (std::size_t v : ChooseIntrinsicViews(
               cam.views, cam.full_size, static_cast<std::size_t>(options_.max_intrinsic_views)))
        chosen.push_back(cam.views[v]);
      try {
        cam.fit = CalibrateIntrinsics(cam.state.camera, cam.full_size, chosen, board_);
        cam.fitted_views = std::move(chosen);
        cam.state.rms_px = cam.fit->rms_px;
        cam.state.covered_cells = cam.fit->covered_cells;
        cam.state.coverage_cells = cam.fit->coverage_cells;
        cam.state.empty_regions = cam.fit->empty_regions;
      } catch (const InputError&) {
        // Not enough usable views yet (degenerate poses): wait for more.
      }
    }
    if (index < static_cast<int>(drifts.size()))
      cam.state.drift = drifts[static_cast<std::size_t>(index)];
    out.push_back(cam.state);
  }
  return out;
}

void LiveCalibration::WriteCoverage(const std::filesystem::path& folder) const {
  for (const auto& [index, cam] : cameras_) {
    if (!cam.fit) continue;
    WriteCoveragePng(folder / ("coverage_" + cam.state.camera + ".png"), cam.full_size,
                     cam.fitted_views, *cam.fit);
  }
}

}  // namespace scanimate::calibration
