// What the shaders know of each camera (CameraBlock), the CPU's projection
// with it, and the per-frame culling of the performer's triangles for each
// view and the shadow pass.
#include "projection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "gl_helpers.h"
#include "renderer_impl.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
namespace internal {
namespace {

// The squared normalised radius up to which the distortion is drawn exactly
// (monotonic, reaching 1.25 x past the image corners), and the radial
// factor there. Throws InputError when the distortion folds over first.
std::pair<double, double> ValidRadius(const Camera& camera) {
  const CameraIntrinsics& in = camera.intrinsics;
  const auto& d = in.distortion;
  double corner = 0;
  for (double u : {-0.5, in.width - 0.5}) {
    for (double v : {-0.5, in.height - 0.5}) {
      corner = std::max(corner, std::hypot((u - in.cx) / in.fx, (v - in.cy) / in.fy));
    }
  }
  auto distorted = [&](double r) {
    const double r2 = r * r;
    return r * (1 + ((d[4] * r2 + d[1]) * r2 + d[0]) * r2);
  };
  const double target = 1.25 * corner;
  const double step = corner / 1000;
  double previous = 0;
  for (double r = step; r < 50 * corner; r += step) {
    const double value = distorted(r);
    if (value <= previous) {
      throw InputError("camera " + camera.name +
                       ": lens distortion folds over before the image corners; cannot render it");
    }
    if (value >= target) return {r * r, value / r};
    previous = value;
  }
  throw InputError("camera " + camera.name + ": lens distortion never reaches the image corners");
}

}  // namespace

CameraBlock MakeCameraBlock(const Camera& camera) {
  CameraBlock block{};
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = camera.rotation_cam_from_world;
  m.topRightCorner<3, 1>() = camera.translation_cam_from_world;
  const std::array<float, 16> gl_m = ToGl(m);
  std::copy(gl_m.begin(), gl_m.end(), block.cam_from_world);
  const CameraIntrinsics& in = camera.intrinsics;
  const auto [r2_valid, outer] = ValidRadius(camera);
  const Eigen::Vector3d centre = camera.CentreInWorld();
  const double values[4][4] = {
      {in.fx, in.fy, in.cx, in.cy},
      {in.distortion[0], in.distortion[1], in.distortion[2], in.distortion[3]},
      {in.distortion[4], r2_valid, double(in.width), double(in.height)},
      {centre.x(), centre.y(), centre.z(), outer}};
  float* targets[4] = {block.focal_centre, block.k1_k2_p1_p2, block.k3_r2valid_w_h,
                       block.centre_outer};
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) targets[i][k] = static_cast<float>(values[i][k]);
  }
  return block;
}

cv::Rect ImageRectangle(const Camera& camera, const Eigen::Vector3d& lo,
                        const Eigen::Vector3d& hi) {
  const int width = camera.intrinsics.width, height = camera.intrinsics.height;
  double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                                 (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d in_camera =
        camera.rotation_cam_from_world * corner + camera.translation_cam_from_world;
    if (in_camera.z() < 0.1) return cv::Rect(0, 0, width, height);
    Eigen::Vector2d pixel;
    camera.Project(corner, &pixel);
    u0 = std::min(u0, pixel.x());
    v0 = std::min(v0, pixel.y());
    u1 = std::max(u1, pixel.x());
    v1 = std::max(v1, pixel.y());
  }
  const double pad = 8 + 0.03 * std::max(width, height);
  const int x0 = std::clamp(static_cast<int>(std::floor(u0 - pad)), 0, width);
  const int y0 = std::clamp(static_cast<int>(std::floor(v0 - pad)), 0, height);
  const int x1 = std::clamp(static_cast<int>(std::ceil(u1 + pad)), 0, width);
  const int y1 = std::clamp(static_cast<int>(std::ceil(v1 + pad)), 0, height);
  return cv::Rect(x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0));
}

}  // namespace internal

using namespace gl;        // NOLINT: the GL entry points
using namespace internal;  // NOLINT

namespace {

// Small-triangle culling. A triangle that holds no sample centre (integer
// image coordinates; texel centres of the shadow map) covers no sample and
// changes nothing in the image, but on llvmpipe it still costs its vertex
// processing and set-up. The performer's triangles are about a pixel, so
// many are such. The margin covers the difference between this float
// projection and the GPU's, and the rasteriser's snapping to 1/256 pixel.
constexpr float kSampleMargin = 1.0f / 32;

// Whether the triangle (u, v)[a, b, c] certainly holds no integer point: none
// in its bounding box, or none of the few there inside its edges (each
// widened by the margin). False when a vertex is NaN (could not be
// projected) or far outside the image, and for large triangles.
bool CoversNoSampleCentre(const float* u, const float* v, int a, int b, int c) {
  const float ua = u[a], ub = u[b], uc = u[c], va = v[a], vb = v[b], vc = v[c];
  const float u_lo = std::min({ua, ub, uc}) - kSampleMargin;
  const float u_hi = std::max({ua, ub, uc}) + kSampleMargin;
  const float v_lo = std::min({va, vb, vc}) - kSampleMargin;
  const float v_hi = std::max({va, vb, vc}) + kSampleMargin;
  // NaN fails every comparison: such a triangle is kept.
  if (!(u_lo > -1e6f && u_hi < 1e6f && v_lo > -1e6f && v_hi < 1e6f)) return false;
  const int x0 = -FloorToInt(-u_lo), x1 = FloorToInt(u_hi);  // ceil, floor
  const int y0 = -FloorToInt(-v_lo), y1 = FloorToInt(v_hi);
  if (x1 < x0 || y1 < y0) return true;  // no integer point in the box
  if ((x1 - x0 + 1) * (y1 - y0 + 1) > 4) return false;
  // Edge functions, positive inside for either winding.
  const float area = (ub - ua) * (vc - va) - (uc - ua) * (vb - va);
  if (std::abs(area) < 1e-6f) return false;  // degenerate: keep, to be safe
  const float sign = area > 0 ? 1.0f : -1.0f;
  const float eu[3] = {ub - ua, uc - ub, ua - uc}, ev[3] = {vb - va, vc - vb, va - vc};
  const float ou[3] = {ua, ub, uc}, ov[3] = {va, vb, vc};
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      bool inside = true;
      for (int e = 0; e < 3 && inside; ++e) {
        const float w = sign * (eu[e] * (y - ov[e]) - ev[e] * (x - ou[e]));
        // Inside the edge, or within the margin of it: w / |edge| >= -margin.
        inside = w >= 0 || w * w <= kSampleMargin * kSampleMargin * (eu[e] * eu[e] + ev[e] * ev[e]);
      }
      if (inside) return false;
    }
  }
  return true;
}

// The image coordinates (pixel centres at integers) of `n` points (stride 6
// floats: position, normal) through one camera, in float with the vertex
// shader's maths (ProjectToClip); NaN where the shader falls back to the
// pinhole (behind the near plane or past the exactly drawn radius).
void ProjectPoints(const CameraBlock& camera, const float* points, Eigen::Index n, float* u,
                   float* v) {
  const float* m = camera.cam_from_world;  // column-major
  const float fx = camera.focal_centre[0], fy = camera.focal_centre[1];
  const float cx = camera.focal_centre[2], cy = camera.focal_centre[3];
  const float k1 = camera.k1_k2_p1_p2[0], k2 = camera.k1_k2_p1_p2[1];
  const float p1 = camera.k1_k2_p1_p2[2], p2 = camera.k1_k2_p1_p2[3];
  const float k3 = camera.k3_r2valid_w_h[0], r2_valid = camera.k3_r2valid_w_h[1];
  constexpr float kNear = 0.05f;  // as the shaders' kNear
  for (Eigen::Index k = 0; k < n; ++k) {
    const float* p = points + 6 * k;
    const float x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
    const float y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
    const float z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
    const float xn = x / z, yn = y / z;
    const float r2 = xn * xn + yn * yn;
    if (!(z > kNear && r2 < r2_valid)) {
      u[k] = v[k] = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    const float radial = 1.0f + ((k3 * r2 + k2) * r2 + k1) * r2;
    const float xd = xn * radial + 2.0f * p1 * xn * yn + p2 * (r2 + 2.0f * xn * xn);
    const float yd = yn * radial + p1 * (r2 + 2.0f * yn * yn) + 2.0f * p2 * xn * yn;
    u[k] = fx * xd + cx;
    v[k] = fy * yd + cy;
  }
}

// The pixels (clamped to the image) that n points at image coordinates
// (u, v) can touch: their bounding box and a pixel more all round; the whole
// image when one could not be projected (NaN).
cv::Rect PixelBox(const float* u, const float* v, Eigen::Index n, const CameraIntrinsics& image) {
  float u0 = std::numeric_limits<float>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (u[k] != u[k]) return cv::Rect(0, 0, image.width, image.height);
    u0 = std::min(u0, u[k]);
    u1 = std::max(u1, u[k]);
    v0 = std::min(v0, v[k]);
    v1 = std::max(v1, v[k]);
  }
  const float limit = 1e6f;
  const int x0 = static_cast<int>(std::clamp(std::floor(u0) - 1, 0.0f, float(image.width)));
  const int y0 = static_cast<int>(std::clamp(std::floor(v0) - 1, 0.0f, float(image.height)));
  const int x1 =
      static_cast<int>(std::clamp(std::ceil(std::min(u1, limit)) + 2, 0.0f, float(image.width)));
  const int y1 =
      static_cast<int>(std::clamp(std::ceil(std::min(v1, limit)) + 2, 0.0f, float(image.height)));
  return cv::Rect(x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0));
}

}  // namespace

// The triangles view `view` draws into `out`: facing its camera (a little
// slack for edge-on triangles: GL culls too) and covering a pixel centre.
GLsizei StudioRenderer::Impl::CullForView(std::size_t view, std::vector<float>* scratch,
                                          GLuint* out, cv::Rect* box) const {
  const Eigen::Index n = performer_vertices;
  scratch->resize(2 * static_cast<std::size_t>(n));
  float* u = scratch->data();
  float* v = u + n;
  const float* data = performer_upload.data();
  ProjectPoints(camera_blocks[view], data, n, u, v);
  *box = PixelBox(u, v, n, cameras[view].intrinsics);
  const Eigen::Vector3f centre = cameras[view].CentreInWorld().cast<float>();
  GLsizei count = 0;
  for (Eigen::Index f = 0; f < performer_F.rows(); ++f) {
    const int a = performer_F(f, 0), b = performer_F(f, 1), c = performer_F(f, 2);
    const Eigen::Vector3f& normal = face_normals[f];
    const Eigen::Vector3f to_camera = centre - Eigen::Vector3f(data + 6 * a);
    const float facing = normal.dot(to_camera);
    if (facing < 0 && facing * facing > 1e-6f * normal.squaredNorm() * to_camera.squaredNorm())
      continue;  // faces away by more than the slack (cos < -1e-3)
    if (options.cull_small_triangles && CoversNoSampleCentre(u, v, a, b, c)) continue;
    out[3 * count] = a;
    out[3 * count + 1] = b;
    out[3 * count + 2] = c;
    ++count;
  }
  return count;
}

// The triangles the shadow pass draws into `out`: facing the light (along a
// light ray into a closed body the nearest surface faces the light) and
// covering a texel centre of the shadow map.
GLsizei StudioRenderer::Impl::CullForShadow(const Eigen::Matrix4d& shadow_clip,
                                            std::vector<float>* scratch, GLuint* out) const {
  const Eigen::Index n = performer_vertices;
  scratch->resize(2 * static_cast<std::size_t>(n));
  float* s = scratch->data();
  float* t = s + n;
  // Texel coordinates (centres at integers) of the orthographic shadow map.
  const float size = static_cast<float>(options.shadow_map_size);
  const Eigen::Matrix<float, 2, 4> to_texel = shadow_clip.topRows<2>().cast<float>();
  const float* data = performer_upload.data();
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector2f clip = to_texel * Eigen::Vector3f(data + 6 * k).homogeneous();
    s[k] = (clip.x() + 1.0f) * 0.5f * size - 0.5f;
    t[k] = (clip.y() + 1.0f) * 0.5f * size - 0.5f;
  }
  const Eigen::Vector3f to_light = -options.light_direction.normalized().cast<float>();
  GLsizei count = 0;
  for (Eigen::Index f = 0; f < performer_F.rows(); ++f) {
    const int a = performer_F(f, 0), b = performer_F(f, 1), c = performer_F(f, 2);
    if (options.cull_small_triangles) {
      const Eigen::Vector3f& normal = face_normals[f];
      const float facing = normal.dot(to_light);
      if (facing < 0 && facing * facing > 1e-6f * normal.squaredNorm()) continue;
      if (CoversNoSampleCentre(s, t, a, b, c)) continue;
    }
    out[3 * count] = a;
    out[3 * count + 1] = b;
    out[3 * count + 2] = c;
    ++count;
  }
  return count;
}

// Every slot's triangles, on two threads (the rasteriser's threads are idle
// now), uploaded into the index buffer.
void StudioRenderer::Impl::CullPerformer(const Eigen::Matrix4d& shadow_clip) {
  const std::size_t slots = static_cast<std::size_t>(performer_F.size());
  const std::size_t views = cameras.size();
  drawn_indices.resize((views + 1) * slots);
  drawn_count.assign(views + 1, 0);
  performer_box.assign(views, cv::Rect());
  // Slot k of thread t: t, t + 2, ...; slot 0 is the shadow pass.
  auto cull = [&](std::size_t first, std::vector<float>* scratch) {
    for (std::size_t slot = first; slot <= views; slot += 2) {
      GLuint* out = drawn_indices.data() + slot * slots;
      drawn_count[slot] = slot == 0 ? CullForShadow(shadow_clip, scratch, out)
                                    : CullForView(slot - 1, scratch, out, &performer_box[slot - 1]);
    }
  };
  OnTwoThreads([&](int thread) { cull(thread, &projected[thread]); });
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  glBindVertexArray(performer_vao);
  for (std::size_t slot = 0; slot <= views; ++slot) {
    glBufferSubData(GL_ELEMENT_ARRAY_BUFFER, slot * slots * sizeof(GLuint),
                    3 * drawn_count[slot] * sizeof(GLuint), drawn_indices.data() + slot * slots);
  }
  glBindVertexArray(0);
}

}  // namespace scanimate::sim
