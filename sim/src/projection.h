#pragma once
// Internal: cameras as the shaders see them, and the CPU's projection with
// them (projection.cc, with the performer's per-view culling).
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "scanimate/core/camera.h"

namespace scanimate::sim::internal {

// std140 layout of CameraData (studio_shaders.h).
struct CameraBlock {
  float cam_from_world[16];
  float focal_centre[4];
  float k1_k2_p1_p2[4];
  float k3_r2valid_w_h[4];
  float centre_outer[4];
};
static_assert(sizeof(CameraBlock) == 128);

// The block of one camera. Throws InputError when its lens distortion folds
// over before the image corners (it could not be drawn).
CameraBlock MakeCameraBlock(const Camera& camera);

// The image rectangle (clamped to the image) holding the projection of the
// box (lo, hi), with a margin for the curvature of distorted edges; the
// whole image when the box reaches behind the camera.
cv::Rect ImageRectangle(const Camera& camera, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

// floor(x) for |x| < 2^31 without a library call (std::floor is one on
// baseline x86-64). Inline: it is in the culling's and the shadow lookup's
// inner loops.
inline int FloorToInt(float x) {
  const int i = static_cast<int>(x);  // truncates towards zero
  return i - (x < static_cast<float>(i) ? 1 : 0);
}

}  // namespace scanimate::sim::internal
