#pragma once
// Means and percentiles of error lists (the reports' figures).
#include <algorithm>
#include <cmath>
#include <vector>

namespace scanimate::calibration::internal {

inline double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0;
  double sum = 0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

// The q-quantile (0..1), nearest rank.
inline double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size()))) - 1;
  const std::size_t rank = std::min(values.size() - 1, k);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(rank),
                   values.end());
  return values[rank];
}

}  // namespace scanimate::calibration::internal
