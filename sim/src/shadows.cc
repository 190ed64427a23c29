// The key light's shadows: the shadow map's projection, where its shadow can
// fall in each view, the studio darkened there and the performer lit through
// it (ShadowLookup, on the CPU).
#include "shadows.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "projection.h"
#include "renderer_impl.h"

namespace scanimate::sim {

using namespace gl;        // NOLINT: the GL entry points
using namespace internal;  // NOLINT

// Each vertex's light (ambient plus the key light through the shadow map),
// the same from every view: once per frame here instead of once per vertex
// and view in the vertex shader.
void StudioRenderer::Impl::LightPerformer() {
  const Eigen::Index n = performer_vertices;
  performer_lighting.resize(static_cast<std::size_t>(n));
  const Eigen::Vector3f to_light = -options.light_direction.normalized().cast<float>();
  const float key = static_cast<float>(options.light_intensity);
  const float ambient = static_cast<float>(options.ambient);
  const float* data = performer_upload.data();
  for (Eigen::Index v = 0; v < n; ++v) {
    const Eigen::Vector3f position(data + 6 * v), normal(data + 6 * v + 3);
    const float facing = normal.dot(to_light);
    performer_lighting[v] =
        ambient +
        (facing > 0 ? key * facing * shadow_lookup.Visibility(position + 0.01f * normal) : 0.0f);
  }
  glBindBuffer(GL_ARRAY_BUFFER, performer_light);
  glBufferSubData(GL_ARRAY_BUFFER, 0, performer_lighting.size() * sizeof(float),
                  performer_lighting.data());
}

// An orthographic projection along the light that holds the casters' box
// (lo, hi) across and the whole studio in depth.
Eigen::Matrix4d StudioRenderer::Impl::ShadowClipFromWorld(const Eigen::Vector3d& lo,
                                                          const Eigen::Vector3d& hi) const {
  const Eigen::Vector3d z = options.light_direction.normalized();
  const Eigen::Vector3d helper =
      std::abs(z.y()) < 0.9 ? Eigen::Vector3d(0, 1, 0) : Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d x = helper.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d light_from_world;
  light_from_world << x.transpose(), y.transpose(), z.transpose();
  Eigen::Vector3d box_lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d box_hi = -box_lo;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                                 (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d p = light_from_world * corner;
    box_lo = box_lo.cwiseMin(p);
    box_hi = box_hi.cwiseMax(p);
  }
  // Depth: from the casters' front to the far side of the studio.
  const double s = options.studio_half_size_m, h = options.wall_height_m;
  double far = box_hi.z();
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? s : -s, (c & 2) ? h : 0.0, (c & 4) ? s : -s);
    far = std::max(far, (light_from_world * corner).z());
  }
  const double margin = 0.05 + options.shadow_softness_m;
  box_lo.head<2>() -= Eigen::Vector2d::Constant(margin);
  box_hi.head<2>() += Eigen::Vector2d::Constant(margin);
  const double near = box_lo.z() - 0.1;
  far += 0.1;
  Eigen::Matrix4d ortho = Eigen::Matrix4d::Identity();
  ortho(0, 0) = 2 / (box_hi.x() - box_lo.x());
  ortho(0, 3) = -(box_hi.x() + box_lo.x()) / (box_hi.x() - box_lo.x());
  ortho(1, 1) = 2 / (box_hi.y() - box_lo.y());
  ortho(1, 3) = -(box_hi.y() + box_lo.y()) / (box_hi.y() - box_lo.y());
  ortho(2, 2) = 2 / (far - near);
  ortho(2, 3) = -(far + near) / (far - near);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.topLeftCorner<3, 3>() = light_from_world;
  return ortho * view;
}

// The image rectangle (x, y, width, height, clamped to the image) holding
// every studio pixel that the casters in the box (lo, hi) can shadow. When
// the box's shadow stays on the floor, that is the box's corners projected
// along the light onto the floor; otherwise the box swept along the light
// down to the floor, clipped to the room. Projected with a margin for the
// curvature of distorted edges; the whole image when the region reaches
// behind the camera or the light does not point down.
cv::Rect StudioRenderer::Impl::ShadowRectangle(const Camera& camera, const Eigen::Vector3d& lo,
                                               const Eigen::Vector3d& hi) const {
  const int width = camera.intrinsics.width, height = camera.intrinsics.height;
  const cv::Rect whole(0, 0, width, height);
  const Eigen::Vector3d light = options.light_direction.normalized();
  if (light.y() > -0.05) return whole;
  const double s = options.studio_half_size_m, h = options.wall_height_m;
  const double margin = 2 * options.shadow_softness_m + 0.05;
  Eigen::Vector3d floor_lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d floor_hi = -floor_lo;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(),
                                 std::max((c & 2) ? hi.y() : lo.y(), 0.0),
                                 (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d on_floor = corner - (corner.y() / light.y()) * light;
    floor_lo = floor_lo.cwiseMin(on_floor);
    floor_hi = floor_hi.cwiseMax(on_floor);
  }
  floor_lo -= Eigen::Vector3d(margin, 0, margin);
  floor_hi += Eigen::Vector3d(margin, 0, margin);
  Eigen::Vector3d region_lo = floor_lo, region_hi = floor_hi;
  if (floor_lo.x() < -s || floor_lo.z() < -s || floor_hi.x() > s || floor_hi.z() > s) {
    // The shadow reaches the walls.
    region_lo = region_lo.cwiseMin(lo - Eigen::Vector3d::Constant(margin));
    region_hi = region_hi.cwiseMax(hi + Eigen::Vector3d::Constant(margin));
    region_lo = region_lo.cwiseMax(Eigen::Vector3d(-s, 0, -s));
    region_hi = region_hi.cwiseMin(Eigen::Vector3d(s, h, s));
  }
  if ((region_lo.array() > region_hi.array()).any()) return cv::Rect();
  return ImageRectangle(camera, region_lo, region_hi);
}

// The static studio's row `y` of view `view` (BGR) darkened where the key
// light is shadowed, inside the view's shadow rectangle: lit - direct * (1 -
// visibility), rounded as the GPU stores it. Pixels the performer or a prop
// covers are overwritten afterwards.
void StudioRenderer::Impl::ShadeStudioRow(std::size_t view, int y, uint8_t* row) const {
  const cv::Rect& box = shadow_box[view];
  if (y < box.y || y >= box.y + box.height) return;
  const uint8_t* direct = static_direct[view].ptr<uint8_t>(y);
  const auto* offset_position = static_offset_position[view].ptr<cv::Vec3f>(y);
  for (int x = box.x; x < box.x + box.width; ++x) {
    const uint8_t* d = direct + 3 * x;
    if ((d[0] | d[1] | d[2]) == 0) continue;  // no key light here: nothing to shadow
    const cv::Vec3f& p = offset_position[x];
    const float shadowed = 1.0f - shadow_lookup.Visibility(Eigen::Vector3f(p[0], p[1], p[2]));
    if (shadowed <= 0) continue;
    uint8_t* target = row + 3 * x;
    for (int c = 0; c < 3; ++c) {
      const float value = static_cast<float>(target[c]) - static_cast<float>(d[c]) * shadowed;
      // Non-negative, so adding 0.5 and truncating rounds to nearest, and
      // costs less than lround in this per-pixel loop.
      // NOLINTNEXTLINE(bugprone-incorrect-roundings)
      target[c] = static_cast<uint8_t>(std::max(value, 0.0f) + 0.5f);
    }
  }
}

}  // namespace scanimate::sim
