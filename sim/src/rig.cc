#include "scanimate/sim/rig.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

namespace scanimate::sim {

bool RigOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "RigOptions: " + reason;
    return false;
  };
  if (num_cameras < 1 || num_cameras > 64) return fail("num_cameras must be in 1..64");
  if (!(radius_m > 0.1 && radius_m < 100)) return fail("radius_m must be in (0.1, 100)");
  if (!(camera_height_m > 0 && camera_height_m < 20)) {
    return fail("camera_height_m must be in (0, 20)");
  }
  if (!(look_at_height_m >= 0 && look_at_height_m < 20)) {
    return fail("look_at_height_m must be in [0, 20)");
  }
  if (!std::isfinite(first_camera_angle_deg)) return fail("first_camera_angle_deg not finite");
  if (width < 16 || width > 1920 || height < 16 || height > 1200) {
    return fail("image size must be between 16x16 and 1920x1200");
  }
  if (!(fps > 0 && fps <= 1000)) return fail("fps must be in (0, 1000]");
  if (!(horizontal_fov_deg > 10 && horizontal_fov_deg < 150)) {
    return fail("horizontal_fov_deg must be in (10, 150)");
  }
  for (double k : {k1, k2, p1, p2, k3}) {
    if (!(std::isfinite(k) && std::abs(k) < 1)) return fail("distortion terms must be in (-1, 1)");
  }
  // The radial factor r (1 + k1 r^2 + k2 r^4 + k3 r^6) must keep increasing
  // out to the image corner (and a margin), or the image folds over.
  const double half_width = std::tan(horizontal_fov_deg * std::numbers::pi / 360);
  const double half_height = half_width * height / width;
  const double corner = std::hypot(half_width, half_height);
  for (int i = 1; i <= 200; ++i) {
    const double r = 1.25 * corner * i / 200;
    const double r2 = r * r;
    const double derivative = 1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 + 7 * k3 * r2 * r2 * r2;
    if (!(derivative > 0.05)) {
      return fail("the radial distortion k1 k2 k3 folds over inside the image");
    }
  }
  return true;
}

Calibration MakeRig(const RigOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  Calibration calibration;
  const double fx =
      0.5 * options.width / std::tan(options.horizontal_fov_deg * std::numbers::pi / 360);
  const Eigen::Vector3d target(0, options.look_at_height_m, 0);
  const Eigen::Vector3d up(0, 1, 0);
  for (int i = 0; i < options.num_cameras; ++i) {
    const double azimuth =
        (options.first_camera_angle_deg + 360.0 * i / options.num_cameras) * std::numbers::pi / 180;
    // Azimuth 0 on +z, increasing counter-clockwise seen from above (+y):
    // towards +x.
    const Eigen::Vector3d centre(options.radius_m * std::sin(azimuth), options.camera_height_m,
                                 options.radius_m * std::cos(azimuth));
    const Eigen::Vector3d z = (target - centre).normalized();
    Eigen::Vector3d x = z.cross(up);
    if (x.norm() < 1e-9) throw std::invalid_argument("MakeRig: a camera looks straight up or down");
    x.normalize();
    const Eigen::Vector3d y = z.cross(x);
    Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.intrinsics.width = options.width;
    camera.intrinsics.height = options.height;
    camera.intrinsics.fx = fx;
    camera.intrinsics.fy = fx;
    camera.intrinsics.cx = 0.5 * (options.width - 1);
    camera.intrinsics.cy = 0.5 * (options.height - 1);
    camera.intrinsics.distortion = {options.k1, options.k2, options.p1, options.p2, options.k3};
    camera.rotation_cam_from_world.row(0) = x.transpose();
    camera.rotation_cam_from_world.row(1) = y.transpose();
    camera.rotation_cam_from_world.row(2) = z.transpose();
    camera.translation_cam_from_world = -camera.rotation_cam_from_world * centre;
    calibration.cameras.push_back(std::move(camera));
  }
  return calibration;
}

}  // namespace scanimate::sim
