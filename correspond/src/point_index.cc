#include "point_index.h"

#include <numeric>

namespace scanimate::correspond {

PointIndex::PointIndex(const Vertices& points, const std::vector<int>& rows) : rows_(rows) {
  if (rows_.empty()) {
    rows_.resize(points.rows());
    std::iota(rows_.begin(), rows_.end(), 0);
  }
  data_.create(static_cast<int>(rows_.size()), 3, CV_32F);
  for (int k = 0; k < data_.rows; ++k)
    for (int d = 0; d < 3; ++d) data_.at<float>(k, d) = static_cast<float>(points(rows_[k], d));
  index_.build(data_, cv::flann::KDTreeIndexParams(1), cvflann::FLANN_DIST_L2);
}

std::pair<int, double> PointIndex::Nearest(const Eigen::Vector3d& query) const {
  Vertices one(1, 3);
  one.row(0) = query.transpose();
  return Nearest(one).front();
}

std::vector<std::pair<int, double>> PointIndex::Nearest(const Vertices& queries) const {
  std::vector<std::pair<int, double>> out;
  if (queries.rows() == 0 || rows_.empty()) return out;
  cv::Mat q(static_cast<int>(queries.rows()), 3, CV_32F);
  for (int k = 0; k < q.rows; ++k)
    for (int d = 0; d < 3; ++d) q.at<float>(k, d) = static_cast<float>(queries(k, d));
  cv::Mat indices, distances;
  index_.knnSearch(q, indices, distances, 1, cv::flann::SearchParams(-1));
  out.reserve(q.rows);
  for (int k = 0; k < q.rows; ++k) {
    const int row = rows_[indices.at<int>(k, 0)];
    out.emplace_back(row, static_cast<double>(distances.at<float>(k, 0)));
  }
  return out;
}

}  // namespace scanimate::correspond
