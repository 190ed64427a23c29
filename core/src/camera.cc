// The camera model's maths; its file is calibration_file.cc.
#include "scanimate/core/camera.h"

#include <Eigen/Dense>

namespace scanimate {

Eigen::Vector3d Camera::CentreInWorld() const {
  return -rotation_cam_from_world.transpose() * translation_cam_from_world;
}

Eigen::Vector2d Camera::DistortAndProject(const Eigen::Vector2d& normalised) const {
  const auto& d = intrinsics.distortion;
  const double x = normalised.x(), y = normalised.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + ((d[4] * r2 + d[1]) * r2 + d[0]) * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {intrinsics.fx * xd + intrinsics.cx, intrinsics.fy * yd + intrinsics.cy};
}

bool Camera::Project(const Eigen::Vector3d& world, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d c = rotation_cam_from_world * world + translation_cam_from_world;
  if (!(c.z() > 0)) return false;
  *pixel = DistortAndProject(Eigen::Vector2d(c.x() / c.z(), c.y() / c.z()));
  return true;
}

}  // namespace scanimate
