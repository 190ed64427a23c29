#include "silhouette_views.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace scanimate::tracking::internal {

Eigen::Vector3d PixelRay(const Camera& camera, const Eigen::Vector2d& pixel) {
  const CameraIntrinsics& k = camera.intrinsics;
  const Eigen::Vector2d distorted((pixel.x() - k.cx) / k.fx, (pixel.y() - k.cy) / k.fy);
  Eigen::Vector2d x = distorted;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d p = camera.DistortAndProject(x);
    const Eigen::Vector2d again((p.x() - k.cx) / k.fx, (p.y() - k.cy) / k.fy);
    x += distorted - again;
  }
  const Eigen::Vector3d in_camera = Eigen::Vector3d(x.x(), x.y(), 1.0).normalized();
  return camera.rotation_cam_from_world.transpose() * in_camera;
}

namespace {

std::string Percent(double fraction) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2g%%", 100.0 * fraction);
  return text;
}

}  // namespace

ViewFrame::ViewFrame(const cv::Mat& mask, const Camera& camera, const ViewOptions& options)
    : camera_(&camera), options_(options) {
  if (mask.empty()) {
    why_unused_ = "no frame";
    return;
  }
  const int pixels = mask.rows * mask.cols;
  const int inside = cv::countNonZero(mask);
  coverage_ = static_cast<double>(inside) / pixels;
  if (inside == 0) {
    why_unused_ = "empty silhouette";
    return;
  }
  if (coverage_ < options.min_coverage) {
    why_unused_ = "silhouette too small (" + Percent(coverage_) + " of the image)";
    return;
  }
  if (coverage_ > options.max_coverage) {
    why_unused_ = "silhouette covers " + Percent(coverage_) + " of the image";
    return;
  }
  used_ = true;

  mask_ = mask;

  // Distance to the silhouette of every outside pixel, at reduced size.
  const int s = options.distance_scale;
  cv::Mat small;
  cv::resize(mask, small, cv::Size((mask.cols + s - 1) / s, (mask.rows + s - 1) / s), 0, 0,
             cv::INTER_AREA);
  cv::Mat outside = small < 128;
  cv::Mat distance;
  cv::distanceTransform(outside, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  distance_.assign(distance.begin<float>(), distance.end<float>());
  for (float& d : distance_) d *= static_cast<float>(s);
  grid_ = std::make_unique<ceres::Grid2D<float, 1>>(distance_.data(), 0, distance.rows, 0,
                                                    distance.cols);
  interpolator_ = std::make_unique<ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>>>(*grid_);

  // Contour samples; the image border is where the view ends, not the body.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  std::size_t length = 0;
  for (const auto& c : contours) length += c.size();
  const std::size_t step =
      std::max<std::size_t>(1, length / static_cast<std::size_t>(options.contour_samples));
  std::size_t k = 0;
  for (const auto& c : contours) {
    const int n = static_cast<int>(c.size());
    for (int j = 0; j < n; ++j) {
      const cv::Point& p = c[j];
      if (k++ % step != 0) continue;
      if (p.x <= 0 || p.y <= 0 || p.x >= mask.cols - 1 || p.y >= mask.rows - 1) continue;
      // The normal across the tangent of a few neighbours, turned outwards
      // (towards the background).
      const int w = std::min(3, n / 2);
      const cv::Point& a = c[(j - w + n) % n];
      const cv::Point& b = c[(j + w) % n];
      Eigen::Vector2d normal(b.y - a.y, -(b.x - a.x));
      if (normal.norm() < 1e-9) continue;
      normal.normalize();
      const int x = static_cast<int>(std::lround(p.x + 2.0 * normal.x()));
      const int y = static_cast<int>(std::lround(p.y + 2.0 * normal.y()));
      if (x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<unsigned char>(y, x) != 0)
        normal = -normal;
      contour_.emplace_back(p.x, p.y);
      contour_normals_.push_back(normal);
    }
  }

  const int o = options.overlap_scale;
  cv::Mat low = small;  // the same reduction when the scales agree (the tracker's)
  if (o != s) {
    cv::resize(mask, low, cv::Size((mask.cols + o - 1) / o, (mask.rows + o - 1) / o), 0, 0,
               cv::INTER_AREA);
  }
  low_mask_ = low >= 128;
  low_mask_ /= 255;
}

Eigen::Vector2d ViewFrame::centroid() const {
  if (mask_.empty()) return Eigen::Vector2d::Zero();
  const cv::Moments moments = cv::moments(mask_, true);
  return Eigen::Vector2d(moments.m10 / moments.m00, moments.m01 / moments.m00);
}

void ViewFrame::OutsideDistance(double u, double v, double* d, double* dd_du, double* dd_dv) const {
  const double s = options_.distance_scale;
  const double c = (u + 0.5) / s - 0.5;
  const double r = (v + 0.5) / s - 0.5;
  double dfdr = 0.0, dfdc = 0.0;
  interpolator_->Evaluate(r, c, d, &dfdr, &dfdc);
  if (dd_du) *dd_du = dfdc / s;
  if (dd_dv) *dd_dv = dfdr / s;
}

}  // namespace scanimate::tracking::internal
