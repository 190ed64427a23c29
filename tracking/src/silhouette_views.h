#pragma once
// One frame's silhouettes prepared for the energy (docs/tracking.md): per
// view the plausibility verdict, the distance transform of the outside read
// through ceres::BiCubicInterpolator, contour samples off the image border
// and a low-resolution copy of the mask for overlap tests.
#include <memory>
#include <string>
#include <vector>

#include <ceres/cubic_interpolation.h>
#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "scanimate/core/camera.h"

namespace scanimate::tracking::internal {

// The camera's pixel of a world point (Camera::Project's maths, on any scalar
// type so that Jets pass through). False when the point is not in front.
template <typename T>
bool ProjectToPixel(const Camera& camera, const Eigen::Matrix<T, 3, 1>& world, T* u, T* v) {
  const Eigen::Matrix<T, 3, 1> x = camera.rotation_cam_from_world.cast<T>() * world +
                                   camera.translation_cam_from_world.cast<T>();
  if (!(x[2] > T(1e-6))) return false;
  const T a = x[0] / x[2];
  const T b = x[1] / x[2];
  const auto& d = camera.intrinsics.distortion;
  const T r2 = a * a + b * b;
  const T radial = T(1.0) + ((T(d[4]) * r2 + T(d[1])) * r2 + T(d[0])) * r2;
  const T xd = a * radial + T(2.0 * d[2]) * a * b + T(d[3]) * (r2 + T(2.0) * a * a);
  const T yd = b * radial + T(d[2]) * (r2 + T(2.0) * b * b) + T(2.0 * d[3]) * a * b;
  *u = T(camera.intrinsics.fx) * xd + T(camera.intrinsics.cx);
  *v = T(camera.intrinsics.fy) * yd + T(camera.intrinsics.cy);
  return true;
}

// The unit direction (world) of the ray through a pixel (lens distortion
// inverted by fixed-point iteration).
Eigen::Vector3d PixelRay(const Camera& camera, const Eigen::Vector2d& pixel);

struct ViewOptions {
  int distance_scale = 2;    // distance transform at 1/distance_scale of the image
  int overlap_scale = 4;     // overlap (IoU) and outline tests at 1/overlap_scale
  int contour_samples = 80;  // about this many contour samples per view
  double min_coverage = 0.0005;
  double max_coverage = 0.6;
};

class ViewFrame {
 public:
  // An empty mask (camera delivered nothing) or an implausible one leaves
  // the view unused, with the reason in why_unused(). The view keeps a
  // reference to the mask's pixels (centroid()): they must not change while
  // the view is in use.
  ViewFrame(const cv::Mat& mask, const Camera& camera, const ViewOptions& options);
  ViewFrame(ViewFrame&&) noexcept = default;
  ViewFrame& operator=(ViewFrame&&) noexcept = default;

  bool used() const { return used_; }
  const std::string& why_unused() const { return why_unused_; }
  const Camera& camera() const { return *camera_; }
  int width() const { return camera_->intrinsics.width; }
  int height() const { return camera_->intrinsics.height; }
  bool InImage(double u, double v) const {
    return u >= -0.5 && v >= -0.5 && u <= width() - 0.5 && v <= height() - 0.5;
  }

  // Distance (full-resolution pixels) from (u, v) to the silhouette, 0
  // inside; with its derivatives when dd_du is not null.
  void OutsideDistance(double u, double v, double* d, double* dd_du, double* dd_dv) const;

  // Contour samples (full-resolution pixels), none on the image border.
  const std::vector<Eigen::Vector2d>& contour() const { return contour_; }
  // The outward unit normal of the silhouette at each contour sample.
  const std::vector<Eigen::Vector2d>& contour_normals() const { return contour_normals_; }
  // The silhouette at 1/overlap_scale (CV_8UC1, 0 or 1).
  const cv::Mat& low_mask() const { return low_mask_; }
  int overlap_scale() const { return options_.overlap_scale; }
  double coverage() const { return coverage_; }
  // Silhouette centroid (full-resolution pixels), computed on each call
  // (only a global search needs it).
  Eigen::Vector2d centroid() const;

 private:
  const Camera* camera_;
  ViewOptions options_;
  bool used_ = false;
  std::string why_unused_;
  double coverage_ = 0.0;
  cv::Mat mask_;                 // the full-resolution mask (shared, not copied) of a used view
  std::vector<float> distance_;  // rows x cols at 1/distance_scale
  std::unique_ptr<ceres::Grid2D<float, 1>> grid_;
  std::unique_ptr<ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>>> interpolator_;
  std::vector<Eigen::Vector2d> contour_;
  std::vector<Eigen::Vector2d> contour_normals_;
  cv::Mat low_mask_;
};

}  // namespace scanimate::tracking::internal
