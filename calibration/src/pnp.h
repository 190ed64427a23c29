#pragma once
// One camera's view of the board on its own: the board's pose from the
// corners (PnP) and how well a pose explains them. Shared by the rig's first
// guess (rig.cc) and the drift check (check.cc).
#include <optional>

#include <Eigen/Geometry>

#include "scanimate/calibration/board.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/core/camera.h"

namespace scanimate::calibration::internal {

Camera MakeCamera(const CameraIntrinsics& in, const Eigen::Isometry3d& cam_from_world);

// Mean pixel error of a view's corners through `cam_from_board`.
double MeanViewError(const CameraIntrinsics& in, const Eigen::Isometry3d& cam_from_board,
                     const BoardView& view, const BoardSpec& board);

// cam_from_board, or nothing with fewer than 6 corners or when PnP fails.
std::optional<Eigen::Isometry3d> SolvePnp(const CameraIntrinsics& in, const BoardView& view,
                                          const BoardSpec& board);

}  // namespace scanimate::calibration::internal
