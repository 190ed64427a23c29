#pragma once
// Nearest-neighbour search over a fixed set of 3-D points (OpenCV's FLANN,
// exact single k-d tree): the correspondence tools' closest-point queries.
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/flann.hpp>

#include "scanimate/core/mesh.h"

namespace scanimate::correspond {

class PointIndex {
 public:
  // The rows `rows` of `points` (all of them when empty).
  explicit PointIndex(const Vertices& points, const std::vector<int>& rows = {});
  // The row of `points` nearest to `query` and its squared distance.
  std::pair<int, double> Nearest(const Eigen::Vector3d& query) const;
  // For many queries at once (faster than one by one).
  std::vector<std::pair<int, double>> Nearest(const Vertices& queries) const;

 private:
  std::vector<int> rows_;
  cv::Mat data_;  // CV_32F, one row per indexed point
  mutable cv::flann::Index index_;
};

}  // namespace scanimate::correspond
