#include "scanimate/calibration/check.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>

#include "pnp.h"
#include "scanimate/core/error.h"
#include "stats.h"

namespace scanimate::calibration {
namespace {

using Pose = Eigen::Isometry3d;

Pose CamFromWorld(const Camera& camera) {
  Pose pose = Pose::Identity();
  pose.linear() = camera.rotation_cam_from_world;
  pose.translation() = camera.translation_cam_from_world;
  return pose;
}

}  // namespace

bool CheckOptions::IsValid(std::string* why) const {
  if (!(moved_px > 0) || min_views < 1) {
    if (why) *why = "CheckOptions: moved_px and min_views must be positive";
    return false;
  }
  return true;
}

DriftCheck::DriftCheck(Calibration calibration, BoardSpec board, CheckOptions options)
    : calibration_(std::move(calibration)), board_(std::move(board)), options_(options) {
  std::string why;
  if (!options_.IsValid(&why) || !board_.IsValid(&why)) throw InputError(why);
  errors_.resize(calibration_.cameras.size());
}

void DriftCheck::Add(int camera, std::int64_t frame, const BoardView& view) {
  if (camera < 0 || camera >= num_cameras() || !view.detection.accepted) return;
  pending_[frame][camera] = view;
  // Cameras' messages of one instant arrive close together: a frame 10
  // behind the newest is complete.
  CompareBefore(pending_.rbegin()->first - 10);
}

void DriftCheck::Compare() { CompareBefore(INT64_MAX); }

void DriftCheck::CompareBefore(std::int64_t end) {
  for (auto it = pending_.begin(); it != pending_.end() && it->first < end;
       it = pending_.erase(it)) {
    const std::map<int, BoardView>& views = it->second;
    if (views.size() < 2) continue;
    // The board in the world as each camera sees it, through the stored
    // calibration.
    std::map<int, Pose> world_from_board;
    for (const auto& [c, view] : views) {
      const Camera& camera = calibration_.cameras[static_cast<std::size_t>(c)];
      const std::optional<Pose> cam_from_board =
          internal::SolvePnp(camera.intrinsics, view, board_);
      if (cam_from_board) world_from_board[c] = CamFromWorld(camera).inverse() * *cam_from_board;
    }
    // Each camera against every other's pose; the median keeps one moved
    // camera from making the others look moved too.
    for (const auto& [c, view] : views) {
      const Camera& camera = calibration_.cameras[static_cast<std::size_t>(c)];
      std::vector<double> against;
      for (const auto& [other, pose] : world_from_board) {
        if (other == c) continue;
        against.push_back(
            internal::MeanViewError(camera.intrinsics, CamFromWorld(camera) * pose, view, board_));
      }
      if (!against.empty())
        errors_[static_cast<std::size_t>(c)].push_back(internal::Percentile(against, 0.5));
    }
  }
}

std::vector<CameraDrift> DriftCheck::Result() {
  Compare();
  std::vector<CameraDrift> out;
  for (int c = 0; c < num_cameras(); ++c) {
    const Camera& camera = calibration_.cameras[static_cast<std::size_t>(c)];
    const std::vector<double>& errors = errors_[static_cast<std::size_t>(c)];
    CameraDrift drift;
    drift.camera = camera.name;
    drift.views = static_cast<int>(errors.size());
    drift.median_px = internal::Percentile(errors, 0.5);
    drift.p95_px = internal::Percentile(errors, 0.95);
    char text[200];
    if (drift.views < options_.min_views) {
      std::snprintf(text, sizeof text, "%s: unknown: %d views shared with another camera (need %d)",
                    camera.name.c_str(), drift.views, options_.min_views);
    } else {
      drift.moved = drift.median_px > options_.moved_px;
      // A turn of the camera by a small angle moves the image by about fx px per radian.
      const double degrees =
          std::atan(drift.median_px / camera.intrinsics.fx) * 180 / std::numbers::pi;
      std::snprintf(text, sizeof text,
                    "%s: %s: %.2f px median drift, %.2f px p95, over %d views (about %.2f deg)",
                    camera.name.c_str(), drift.moved ? "moved" : "ok", drift.median_px,
                    drift.p95_px, drift.views, degrees);
    }
    drift.verdict = text;
    out.push_back(drift);
  }
  return out;
}

}  // namespace scanimate::calibration
