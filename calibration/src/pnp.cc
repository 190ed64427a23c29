#include "pnp.h"

#include <opencv2/calib3d.hpp>

namespace scanimate::calibration::internal {

using Pose = Eigen::Isometry3d;

Camera MakeCamera(const CameraIntrinsics& in, const Pose& cam_from_world) {
  Camera camera;
  camera.intrinsics = in;
  camera.rotation_cam_from_world = cam_from_world.linear();
  camera.translation_cam_from_world = cam_from_world.translation();
  return camera;
}

double MeanViewError(const CameraIntrinsics& in, const Pose& cam_from_board, const BoardView& view,
                     const BoardSpec& board) {
  const Camera camera = MakeCamera(in, cam_from_board);
  double sum = 0;
  for (std::size_t k = 0; k < view.detection.ids.size(); ++k) {
    Eigen::Vector2d pixel;
    if (!camera.Project(board.corners[static_cast<std::size_t>(view.detection.ids[k])], &pixel)) {
      return 1e9;
    }
    sum += (pixel - view.detection.pixels[k]).norm();
  }
  return sum / static_cast<double>(std::max<std::size_t>(1, view.detection.ids.size()));
}

std::optional<Pose> SolvePnp(const CameraIntrinsics& in, const BoardView& view,
                             const BoardSpec& board) {
  if (view.detection.ids.size() < 6) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t k = 0; k < view.detection.ids.size(); ++k) {
    const Eigen::Vector3d& c = board.corners[static_cast<std::size_t>(view.detection.ids[k])];
    object.emplace_back(c.x(), c.y(), c.z());
    image.emplace_back(view.detection.pixels[k].x(), view.detection.pixels[k].y());
  }
  const cv::Matx33d K(in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  const std::vector<double> d(in.distortion.begin(), in.distortion.end());
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, image, K, d, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return std::nullopt;
  cv::solvePnP(object, image, K, d, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Pose pose = Pose::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = r.at<double>(i, j);
    pose.translation()[i] = tvec.at<double>(i);
  }
  return pose;
}

}  // namespace scanimate::calibration::internal
