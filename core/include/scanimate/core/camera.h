#pragma once
// The camera model (OpenCV's pinhole with k1 k2 p1 p2 k3 lens distortion) and
// the rig calibration file.
//
// Conventions (docs/conventions.md): the world is in metres, y up, the floor
// is y = 0. A camera frame is OpenCV's: x right, y down, z forward (the
// viewing direction). A camera holds cam_from_world: x_cam = R x_world + t.
// Pixel coordinates are OpenCV's: (0, 0) is the centre of the top-left pixel,
// u to the right, v down.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace scanimate {

struct CameraIntrinsics {
  int width = 0;                       // image size in pixels
  int height = 0;                      //
  double fx = 0;                       // focal lengths in pixels
  double fy = 0;                       //
  double cx = 0;                       // principal point in pixels
  double cy = 0;                       //
  std::array<double, 5> distortion{};  // OpenCV order k1 k2 p1 p2 k3
};

struct Camera {
  std::string name;  // "cam0" ...
  CameraIntrinsics intrinsics;
  Eigen::Matrix3d rotation_cam_from_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_cam_from_world = Eigen::Vector3d::Zero();

  // The optical centre in world coordinates: -R^T t.
  Eigen::Vector3d CentreInWorld() const;
  // The pixel of a world point, with lens distortion (the same maths as
  // cv::projectPoints). False, leaving `pixel` untouched, when the point is
  // not in front of the camera (z_cam <= 0). The pixel may lie outside the
  // image.
  bool Project(const Eigen::Vector3d& world, Eigen::Vector2d* pixel) const;
  // The pixel of a point given in normalised camera coordinates (x/z, y/z).
  Eigen::Vector2d DistortAndProject(const Eigen::Vector2d& normalised) const;
};

struct Calibration {
  std::vector<Camera> cameras;
};

// Writes the calibration as an OpenCV FileStorage YAML file (the keys are in
// docs/calibration.md; written as text, OpenCV tools read it), through a temporary file renamed into place. Throws
// InputError naming the file when it cannot be written, and std::invalid_argument
// when a camera is not valid (empty or duplicate names, non-positive size or
// focal length, non-finite numbers, R not a rotation).
void WriteCalibration(const std::filesystem::path& file, const Calibration& calibration);

// Reads a file written by WriteCalibration (or by hand / OpenCV tools with the
// same keys), with yaml-cpp, not OpenCV's parser. Throws InputError
// "FILE:LINE: KEY: what" on anything missing or malformed.
Calibration ReadCalibration(const std::filesystem::path& file);

}  // namespace scanimate
