#pragma once
// Internal: the key light's visibility on the CPU from the shadow map (the
// shadow pass itself is in StudioRenderer::Impl::Draw; shadows.cc holds the
// shadow map's projection, the studio's shadows and the performer's light).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "projection.h"

namespace scanimate::sim::internal {

// The key light's visibility at world points (already moved off their
// surface) from the variance shadow map's moments, exactly as the shaders'
// VisibilityAt: bilinear between texel centres, (1, 1) beyond the map. Per
// pixel of the studio's shadows and per vertex of the performer, so the
// common case (no caster near in the map: lit) is kept short.
class ShadowLookup {
 public:
  ShadowLookup() = default;
  // `moments`: CV_32FC2, square, kept by the caller; `shadow_from_world`:
  // world -> [0, 1]^3 of the map (orthographic).
  ShadowLookup(const cv::Mat& moments, const Eigen::Matrix4f& shadow_from_world)
      : moments_(moments.ptr<cv::Vec2f>(0)),
        size_(moments.cols),
        blocks_((moments.cols + kBlock - 1) / kBlock),
        to_map_(shadow_from_world.topRows<3>()) {
    // Blocks of the map with a caster in them or a neighbour: elsewhere
    // every tap is the cleared (1, 1) (to float rounding) and a point lit.
    std::vector<uint8_t> busy(static_cast<std::size_t>(blocks_) * blocks_, 0);
    for (int j = 0; j < size_; ++j) {
      const cv::Vec2f* row = moments.ptr<cv::Vec2f>(j);
      for (int i = 0; i < size_; ++i) {
        if (row[i][0] < kEmpty) busy[(j / kBlock) * blocks_ + i / kBlock] = 1;
      }
    }
    near_caster_.assign(busy.size(), 0);
    for (int by = 0; by < blocks_; ++by) {
      for (int bx = 0; bx < blocks_; ++bx) {
        if (!busy[by * blocks_ + bx]) continue;
        for (int y = std::max(by - 1, 0); y <= std::min(by + 1, blocks_ - 1); ++y) {
          for (int x = std::max(bx - 1, 0); x <= std::min(bx + 1, blocks_ - 1); ++x) {
            near_caster_[y * blocks_ + x] = 1;
          }
        }
      }
    }
  }

  float Visibility(const Eigen::Vector3f& world) const {
    const Eigen::Vector3f s = to_map_.leftCols<3>() * world + to_map_.col(3);
    const float x = s.x() * size_ - 0.5f, y = s.y() * size_ - 0.5f;
    // Beyond the map (NaN too), every tap is the border (1, 1): lit.
    if (!(x > -1.0f && y > -1.0f && x < size_ && y < size_)) return Vsm(1, 1, s.z());
    const int x0 = FloorToInt(x), y0 = FloorToInt(y);
    const int block = (std::max(y0, 0) / kBlock) * blocks_ + std::max(x0, 0) / kBlock;
    if (!near_caster_[block]) return 1.0f;
    const float fx = x - x0, fy = y - y0;
    cv::Vec2f t00, t10, t01, t11;
    if (x0 >= 0 && y0 >= 0 && x0 + 1 < size_ && y0 + 1 < size_) {
      const cv::Vec2f* texel = moments_ + static_cast<std::ptrdiff_t>(y0) * size_ + x0;
      t00 = texel[0], t10 = texel[1], t01 = texel[size_], t11 = texel[size_ + 1];
    } else {
      t00 = Texel(x0, y0), t10 = Texel(x0 + 1, y0), t01 = Texel(x0, y0 + 1),
      t11 = Texel(x0 + 1, y0 + 1);
    }
    const float mean =
        (t00[0] * (1 - fx) + t10[0] * fx) * (1 - fy) + (t01[0] * (1 - fx) + t11[0] * fx) * fy;
    if (s.z() - mean <= 0) return 1.0f;
    const float square =
        (t00[1] * (1 - fx) + t10[1] * fx) * (1 - fy) + (t01[1] * (1 - fx) + t11[1] * fx) * fy;
    return Vsm(mean, square, s.z());
  }

 private:
  cv::Vec2f Texel(int i, int j) const {
    if (i < 0 || j < 0 || i >= size_ || j >= size_) return cv::Vec2f(1, 1);
    return moments_[static_cast<std::ptrdiff_t>(j) * size_ + i];
  }
  // Chebyshev's bound on the moments, with less light bleeding.
  static float Vsm(float mean, float square, float depth) {
    const float d = depth - mean;
    if (d <= 0) return 1.0f;
    const float variance = std::max(square - mean * mean, 4e-7f);
    return std::clamp((variance / (variance + d * d) - 0.3f) / 0.7f, 0.0f, 1.0f);
  }

  static constexpr int kBlock = 8;          // texels per side of a block
  static constexpr float kEmpty = 0.9999f;  // below: a caster's depth, not the clear value
  const cv::Vec2f* moments_ = nullptr;
  int size_ = 0, blocks_ = 0;
  Eigen::Matrix<float, 3, 4> to_map_ = Eigen::Matrix<float, 3, 4>::Zero();
  std::vector<uint8_t> near_caster_;  // per block
};

}  // namespace scanimate::sim::internal
