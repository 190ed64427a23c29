#include "scanimate/sim/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "egl_context.h"
#include "gl_functions.h"
#include "scanimate/core/error.h"
#include "studio_shaders.h"

namespace scanimate::sim {
namespace {

using namespace gl;  // NOLINT: the GL entry points

constexpr int kMaxCameras = 64;
constexpr double kStudioCellM = 0.25;  // studio tessellation (lens distortion is per vertex)

// ---------------------------------------------------------------------------
// GL helpers.

GLuint CompileShader(GLenum type, const std::vector<const char*>& sources) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, static_cast<GLsizei>(sources.size()), sources.data(), nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw std::runtime_error(std::string("StudioRenderer: shader compilation failed: ") + log);
  }
  return shader;
}

GLuint LinkProgram(const std::vector<const char*>& vertex,
                   const std::vector<const char*>& fragment) {
  const GLuint vs = CompileShader(GL_VERTEX_SHADER, vertex);
  const GLuint fs = CompileShader(GL_FRAGMENT_SHADER, fragment);
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    glDeleteProgram(program);
    throw std::runtime_error(std::string("StudioRenderer: shader link failed: ") + log);
  }
  return program;
}

void CheckGl(const char* where) {
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04x", error);
    throw std::runtime_error(std::string("StudioRenderer: OpenGL error ") + code + " in " + where);
  }
}

GLuint MakeTexture(const cv::Mat& bgr, bool repeat) {
  cv::Mat image = bgr.isContinuous() ? bgr : bgr.clone();
  const int levels = 1 + static_cast<int>(std::floor(std::log2(std::max(image.cols, image.rows))));
  GLuint texture = 0;
  glGenTextures(1, &texture);
  glBindTexture(GL_TEXTURE_2D, texture);
  glTexStorage2D(GL_TEXTURE_2D, levels, GL_RGBA8, image.cols, image.rows);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, image.cols, image.rows, GL_BGR, GL_UNSIGNED_BYTE,
                  image.data);
  glGenerateMipmap(GL_TEXTURE_2D);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  const GLint wrap = repeat ? GL_REPEAT : GL_CLAMP_TO_EDGE;
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, wrap);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap);
  return texture;
}

// Column-major float copy of a 4x4 matrix for glUniformMatrix4fv.
std::array<float, 16> ToGl(const Eigen::Matrix4d& m) {
  std::array<float, 16> out;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) out[c * 4 + r] = static_cast<float>(m(r, c));
  }
  return out;
}

// A static textured mesh: position, normal, uv interleaved, and indices.
struct TexturedMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei index_count = 0;
};

TexturedMesh UploadTextured(const std::vector<float>& vertices,
                            const std::vector<GLuint>& indices) {
  TexturedMesh mesh;
  glGenVertexArrays(1, &mesh.vao);
  glBindVertexArray(mesh.vao);
  glGenBuffers(1, &mesh.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, mesh.vbo);
  glBufferData(GL_ARRAY_BUFFER, vertices.size() * sizeof(float), vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &mesh.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, indices.size() * sizeof(GLuint), indices.data(),
               GL_STATIC_DRAW);
  const GLsizei stride = 8 * sizeof(float);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<void*>(3 * sizeof(float)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<void*>(6 * sizeof(float)));
  glBindVertexArray(0);
  mesh.index_count = static_cast<GLsizei>(indices.size());
  return mesh;
}

void DeleteTextured(TexturedMesh* mesh) {
  glDeleteVertexArrays(1, &mesh->vao);
  glDeleteBuffers(1, &mesh->vbo);
  glDeleteBuffers(1, &mesh->ibo);
  *mesh = TexturedMesh{};
}

// A rectangle of the studio, `nu` x `nv` cells: corner + a*u + b*v, u and v in
// [0,1], normal n, texture coordinates (u * tu, v * tv) (+ offset).
void AddGrid(const Eigen::Vector3d& corner, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
             const Eigen::Vector3d& n, int nu, int nv, const Eigen::Vector2d& uv0,
             const Eigen::Vector2d& uv1, std::vector<float>* vertices,
             std::vector<GLuint>* indices) {
  const GLuint base = static_cast<GLuint>(vertices->size() / 8);
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) {
      const double u = static_cast<double>(i) / nu, v = static_cast<double>(j) / nv;
      const Eigen::Vector3d p = corner + u * a + v * b;
      const Eigen::Vector2d t =
          uv0 + Eigen::Vector2d(u * (uv1.x() - uv0.x()), v * (uv1.y() - uv0.y()));
      for (double x : {p.x(), p.y(), p.z(), n.x(), n.y(), n.z(), t.x(), t.y()}) {
        vertices->push_back(static_cast<float>(x));
      }
    }
  }
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const GLuint p = base + j * (nu + 1) + i, q = p + 1, r = p + (nu + 1), s = r + 1;
      indices->insert(indices->end(), {p, q, r, q, s, r});
    }
  }
}

// ---------------------------------------------------------------------------
// Procedural studio textures (seeded).

// Floor: square tiles, `tiles` x `tiles` per texture, grout lines, per-tile
// tone, fine speckle.
cv::Mat MakeFloorTexture(uint32_t seed, int tiles) {
  constexpr int kSize = 1024;
  cv::RNG rng(seed * 2654435761u + 17);
  cv::Mat texture(kSize, kSize, CV_8UC3);
  const int tile_px = kSize / tiles;
  for (int ty = 0; ty < tiles; ++ty) {
    for (int tx = 0; tx < tiles; ++tx) {
      const double tone = rng.uniform(0.75, 1.0);
      const cv::Scalar colour(150 * tone, 175 * tone, 190 * tone);  // BGR: warm stone
      texture(cv::Rect(tx * tile_px, ty * tile_px, tile_px, tile_px)).setTo(colour);
    }
  }
  cv::Mat blotch(32, 32, CV_32FC1);
  rng.fill(blotch, cv::RNG::NORMAL, 0, 14);
  cv::resize(blotch, blotch, texture.size(), 0, 0, cv::INTER_CUBIC);
  cv::Mat speckle(kSize, kSize, CV_32FC1);
  rng.fill(speckle, cv::RNG::NORMAL, 0, 10);
  cv::GaussianBlur(speckle, speckle, cv::Size(3, 3), 0.8);
  cv::Mat variation = blotch + speckle;
  cv::Mat channels[3];
  cv::split(texture, channels);
  for (cv::Mat& channel : channels) {
    cv::Mat f;
    channel.convertTo(f, CV_32F);
    f += variation;
    f.convertTo(channel, CV_8U);
  }
  cv::merge(channels, 3, texture);
  const int grout = std::max(2, tile_px / 64);
  for (int k = 0; k < tiles; ++k) {
    const int x = k * tile_px;
    texture(cv::Rect(x, 0, grout, kSize)).setTo(cv::Scalar(70, 80, 85));
    texture(cv::Rect(0, x, kSize, grout)).setTo(cv::Scalar(70, 80, 85));
  }
  return texture;
}

// Walls: painted panels with soft blotches, panel seams, a skirting board at
// the bottom (v = 1 is the floor) and a few coloured posters.
cv::Mat MakeWallTexture(uint32_t seed) {
  constexpr int kWidth = 1024, kHeight = 512;  // 8 m x 4 m
  cv::RNG rng(seed * 2246822519u + 91);
  cv::Mat texture(kHeight, kWidth, CV_8UC3, cv::Scalar(175, 165, 150));  // BGR: grey-blue paint
  cv::Mat blotch(16, 32, CV_32FC1);
  rng.fill(blotch, cv::RNG::NORMAL, 0, 12);
  cv::resize(blotch, blotch, texture.size(), 0, 0, cv::INTER_CUBIC);
  cv::Mat speckle(kHeight, kWidth, CV_32FC1);
  rng.fill(speckle, cv::RNG::NORMAL, 0, 5);
  cv::Mat variation = blotch + speckle;
  cv::Mat channels[3];
  cv::split(texture, channels);
  for (cv::Mat& channel : channels) {
    cv::Mat f;
    channel.convertTo(f, CV_32F);
    f += variation;
    f.convertTo(channel, CV_8U);
  }
  cv::merge(channels, 3, texture);
  for (int x = 0; x < kWidth; x += 154) {  // seams every 1.2 m
    texture(cv::Rect(x, 0, 2, kHeight)).setTo(cv::Scalar(120, 115, 105));
  }
  for (int k = 0; k < 3; ++k) {  // posters
    const int w = rng.uniform(60, 140), h = rng.uniform(80, 160);
    const int x = rng.uniform(0, kWidth - w), y = rng.uniform(60, 300);
    const cv::Scalar colour(rng.uniform(30, 230), rng.uniform(30, 230), rng.uniform(30, 230));
    texture(cv::Rect(x, y, w, h)).setTo(colour);
    cv::rectangle(texture, cv::Rect(x + 8, y + 8, w - 16, h / 3),
                  cv::Scalar(255, 255, 255) - colour, cv::FILLED);
  }
  texture(cv::Rect(0, kHeight - 13, kWidth, 13)).setTo(cv::Scalar(60, 70, 80));  // skirting
  return texture;
}

// ---------------------------------------------------------------------------
// Camera data for the shaders.

// std140 layout of CameraData (studio_shaders.h).
struct CameraBlock {
  float cam_from_world[16];
  float focal_centre[4];
  float k1_k2_p1_p2[4];
  float k3_r2valid_w_h[4];
  float centre_outer[4];
};
static_assert(sizeof(CameraBlock) == 128);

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

uint32_t HashSeed(uint32_t v) {  // PCG output permutation
  const uint32_t state = v * 747796405u + 2891336453u;
  const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// Small-triangle culling. A triangle that holds no sample centre (integer
// image coordinates; texel centres of the shadow map) covers no sample and
// changes nothing in the image, but on llvmpipe it still costs its vertex
// processing and set-up. The performer's triangles are about a pixel, so
// many are such. The margin covers the difference between this float
// projection and the GPU's, and the rasteriser's snapping to 1/256 pixel.
constexpr float kSampleMargin = 1.0f / 32;

// floor(x) for |x| < 2^31 without a library call (std::floor is one on
// baseline x86-64).
int FloorToInt(float x) {
  const int i = static_cast<int>(x);  // truncates towards zero
  return i - (x < static_cast<float>(i) ? 1 : 0);
}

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

// The image rectangle (clamped to the image) holding the projection of the
// box (lo, hi), with a margin for the curvature of distorted edges; the
// whole image when the box reaches behind the camera.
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

// work(1) on a helper thread and work(0) on this one; the first failure of
// either is rethrown here once both are done.
void OnTwoThreads(const std::function<void(int)>& work) {
  std::exception_ptr failure;
  std::thread helper([&] {
    try {
      work(1);
    } catch (...) {
      failure = std::current_exception();
    }
  });
  try {
    work(0);
  } catch (...) {
    helper.join();
    throw;
  }
  helper.join();
  if (failure) std::rethrow_exception(failure);
}

// The smallest rectangle holding both (an empty one holds nothing).
cv::Rect Union(const cv::Rect& a, const cv::Rect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return a | b;
}

struct Program {
  GLuint id = 0;
  GLint camera_index = -1, shadow_moments = -1, shadow_from_world = -1, shadows_on = -1,
        source = -1, step_texels = -1, radius = -1, to_light = -1, key_light = -1,
        ambient_light = -1, noise_sigma = -1, noise_key = -1, world_from_model = -1, albedo = -1,
        rest_min = -1, rest_max = -1;

  void Locate() {
    auto at = [&](const char* name) { return glGetUniformLocation(id, name); };
    camera_index = at("camera_index");
    shadow_moments = at("shadow_moments");
    shadow_from_world = at("shadow_from_world");
    shadows_on = at("shadows_on");
    source = at("source");
    step_texels = at("step_texels");
    radius = at("radius");
    to_light = at("to_light");
    key_light = at("key_light");
    ambient_light = at("ambient_light");
    world_from_model = at("world_from_model");
    albedo = at("albedo");
    rest_min = at("rest_min");
    rest_max = at("rest_max");
    const GLuint block = glGetUniformBlockIndex(id, "Cameras");
    if (block != GL_INVALID_INDEX) glUniformBlockBinding(id, block, 0);
  }
};

struct Prop {
  TexturedMesh mesh;
  GLuint texture = 0;
  Eigen::Isometry3d world_from_prop = Eigen::Isometry3d::Identity();
  bool visible = false;
  Eigen::Matrix<double, Eigen::Dynamic, 3> corners;  // bounding box corners, prop frame
};

}  // namespace

// ---------------------------------------------------------------------------

bool StudioOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "StudioOptions: " + reason;
    return false;
  };
  if (!(studio_half_size_m >= 1 && studio_half_size_m <= 50)) {
    return fail("studio_half_size_m must be in [1, 50]");
  }
  if (!(wall_height_m >= 1 && wall_height_m <= 20)) return fail("wall_height_m must be in [1, 20]");
  if (!(tile_size_m >= 0.05 && tile_size_m <= 5)) return fail("tile_size_m must be in [0.05, 5]");
  if (!light_direction.allFinite() || light_direction.norm() < 1e-9) {
    return fail("light_direction must be a finite non-zero vector");
  }
  if (!(light_intensity >= 0 && light_intensity <= 10)) {
    return fail("light_intensity must be in [0, 10]");
  }
  if (!(ambient >= 0 && ambient <= 10)) return fail("ambient must be in [0, 10]");
  if (!(sensor_noise_sigma >= 0 && sensor_noise_sigma <= 50)) {
    return fail("sensor_noise_sigma must be in [0, 50] levels");
  }
  if (!(shadow_softness_m >= 0 && shadow_softness_m <= 1)) {
    return fail("shadow_softness_m must be in [0, 1]");
  }
  if (shadow_map_size < 64 || shadow_map_size > 4096) {
    return fail("shadow_map_size must be in 64..4096");
  }
  return true;
}

struct StudioRenderer::Impl {
  EglContext egl;
  StudioOptions options;
  std::vector<Camera> cameras;
  // Atlas: every camera's view in one framebuffer, camera i at viewport_[i].
  std::vector<std::array<int, 2>> viewport_origin;
  int atlas_width = 0, atlas_height = 0;
  GLuint atlas_fbo = 0, atlas_colour = 0, atlas_depth = 0, pack_buffer = 0;
  // Variance shadow map: moments rendered into shadow_moments, read back into
  // shadow_blurred, blurred there on the CPU (cheaper than two passes on
  // llvmpipe) and uploaded again; the performer's vertices are lit from it
  // on the CPU.
  GLuint shadow_depth = 0, shadow_moments = 0, shadow_fbo = 0;
  cv::Mat shadow_blurred;  // CV_32FC2
  GLuint camera_ubo = 0;
  Program performer_program, textured_program, shadow_program;
  GLint shadow_clip_from_model = -1;
  // Performer.
  GLuint performer_vao = 0, performer_dynamic = 0, performer_rest = 0, performer_ibo = 0,
         performer_light = 0;
  Triangles performer_F;
  Eigen::Index performer_vertices = 0;
  std::vector<float> performer_upload;        // per vertex position + normal
  std::vector<Eigen::Vector3f> face_normals;  // posed, area-weighted
  std::vector<float> performer_lighting;      // per vertex, uploaded to its buffer
  // The triangles drawn, culled on the CPU (llvmpipe's cost is per triangle
  // submitted): slot 0 for the shadow pass (facing the light), slot i + 1 for
  // view i (facing the camera); each covers a sample centre. One slot holds
  // up to all triangles, in the index buffer as here.
  std::vector<GLuint> drawn_indices;
  std::vector<GLsizei> drawn_count;
  // Per view, the image rectangle of the performer's vertices (CullForView)
  // and of everything drawn this frame; outside it the view is the static
  // studio, neither cleared nor read back.
  std::vector<cv::Rect> performer_box, drawn_box;
  // Per view, the image rectangle where the casters' shadow can fall on the
  // studio this frame (empty: no shadow), and the shadow map to look it up.
  std::vector<cv::Rect> shadow_box;
  ShadowLookup shadow_lookup;  // this frame's, over shadow_blurred
  // What the shaders know of each camera, as the CPU projects with it.
  std::vector<CameraBlock> camera_blocks;
  std::vector<float> projected[2];  // CullPerformer's scratch, u then v, per thread
  Eigen::Vector3d rest_min = Eigen::Vector3d::Zero(), rest_max = Eigen::Vector3d::Zero();
  std::vector<Prop> props;

  Impl(const Calibration& rig, const StudioOptions& studio_options);
  ~Impl();
  void RenderStudioGbuffer();
  void UploadPerformer(const Vertices& posed_V, Eigen::Vector3d* lo, Eigen::Vector3d* hi);
  void CullPerformer(const Eigen::Matrix4d& shadow_clip);
  void LightPerformer();
  GLsizei CullForView(std::size_t view, std::vector<float>* scratch, GLuint* out,
                      cv::Rect* box) const;
  GLsizei CullForShadow(const Eigen::Matrix4d& shadow_clip, std::vector<float>* scratch,
                        GLuint* out) const;
  Eigen::Matrix4d ShadowClipFromWorld(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
  cv::Rect ShadowRectangle(const Camera& camera, const Eigen::Vector3d& lo,
                           const Eigen::Vector3d& hi) const;
  void Draw(bool with_performer, const FrameConditions& conditions,
            std::vector<CameraImages>* images, const Vertices* posed_V);
  void SetFrameUniforms(const Program& program, const Eigen::Matrix4d& shadow_from_world,
                        bool shadows_on) const;
  void ReadBack(const FrameConditions& conditions, std::vector<CameraImages>* images);
  void ComposeView(const FrameConditions& conditions, std::size_t view, const uint8_t* bgra,
                   std::size_t step, CameraImages* out) const;
  // Gaussian sensor noise in 8-bit levels, rounded, split into its positive
  // and negative parts; each row of each image reads it from an offset drawn
  // from the seed, the camera and the row.
  std::vector<uint8_t> noise_up, noise_down;
  // The lit, unshadowed studio per camera (BGR), composited on the CPU where
  // nothing was drawn: cheaper on llvmpipe than drawing or copying it. With
  // it, for the shadows on the studio (also on the CPU: on llvmpipe a pass
  // of four texture fetches per pixel cost a sixth of the frame), the key
  // light's share of each pixel (BGR) and the world position 1 cm off its
  // surface (CV_32FC3; zero where there is no surface).
  std::vector<cv::Mat> static_studio, static_direct, static_offset_position;
  void ShadeStudioRow(std::size_t view, int y, uint8_t* row) const;
};

StudioRenderer::Impl::Impl(const Calibration& rig, const StudioOptions& studio_options)
    : options(studio_options), cameras(rig.cameras) {
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  int cell_width = 0, cell_height = 0;
  for (const Camera& camera : cameras) {
    cell_width = std::max(cell_width, camera.intrinsics.width);
    cell_height = std::max(cell_height, camera.intrinsics.height);
  }
  // The most compact grid of cells that fits the largest texture.
  const int n = static_cast<int>(cameras.size());
  int best_columns = 0;
  long best_area = std::numeric_limits<long>::max();
  for (int columns = 1; columns <= n; ++columns) {
    const int rows = (n + columns - 1) / columns;
    if (columns * cell_width > max_size || rows * cell_height > max_size) continue;
    const long area = static_cast<long>(columns * cell_width) * (rows * cell_height) +
                      std::abs(columns * cell_width - rows * cell_height);
    if (area < best_area) {
      best_area = area;
      best_columns = columns;
    }
  }
  if (best_columns == 0) {
    throw InputError("StudioRenderer: " + std::to_string(n) + " views of " +
                     std::to_string(cell_width) + "x" + std::to_string(cell_height) +
                     " do not fit one framebuffer of at most " + std::to_string(max_size));
  }
  atlas_width = best_columns * cell_width;
  atlas_height = ((n + best_columns - 1) / best_columns) * cell_height;
  for (int i = 0; i < n; ++i) {
    viewport_origin.push_back({(i % best_columns) * cell_width, (i / best_columns) * cell_height});
  }

  if (options.sensor_noise_sigma > 0) {
    // 4 M samples plus a row, so any row can start anywhere in the first 4 M.
    const std::size_t size = (std::size_t{1} << 22) + 3 * static_cast<std::size_t>(cell_width);
    noise_up.resize(size);
    noise_down.resize(size);
    std::mt19937 generator(0x5eed);
    std::normal_distribution<double> normal(0.0, options.sensor_noise_sigma);
    for (std::size_t k = 0; k < size; ++k) {
      const long sample = std::clamp(std::lround(normal(generator)), -255L, 255L);
      noise_up[k] = static_cast<uint8_t>(std::max(sample, 0L));
      noise_down[k] = static_cast<uint8_t>(std::max(-sample, 0L));
    }
  }
  std::vector<CameraBlock> blocks(kMaxCameras);
  for (int i = 0; i < n; ++i) blocks[i] = MakeCameraBlock(cameras[i]);
  camera_blocks.assign(blocks.begin(), blocks.begin() + n);
  glGenBuffers(1, &camera_ubo);
  glBindBuffer(GL_UNIFORM_BUFFER, camera_ubo);
  glBufferData(GL_UNIFORM_BUFFER, blocks.size() * sizeof(CameraBlock), blocks.data(),
               GL_STATIC_DRAW);
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, camera_ubo);

  // Framebuffers.
  glGenTextures(1, &atlas_colour);
  glBindTexture(GL_TEXTURE_2D, atlas_colour);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, atlas_width, atlas_height);
  glGenTextures(1, &atlas_depth);
  glBindTexture(GL_TEXTURE_2D, atlas_depth);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT24, atlas_width, atlas_height);
  glGenFramebuffers(1, &atlas_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, atlas_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, atlas_colour, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, atlas_depth, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("StudioRenderer: the view atlas framebuffer is incomplete");
  }
  glGenBuffers(1, &pack_buffer);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, pack_buffer);
  glBufferData(GL_PIXEL_PACK_BUFFER, static_cast<GLsizeiptr>(atlas_width) * atlas_height * 4,
               nullptr, GL_STREAM_READ);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);

  const int shadow_size = options.shadow_map_size;
  glGenTextures(1, &shadow_depth);
  glBindTexture(GL_TEXTURE_2D, shadow_depth);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT24, shadow_size, shadow_size);
  glGenTextures(1, &shadow_moments);
  {
    glBindTexture(GL_TEXTURE_2D, shadow_moments);
    glTexStorage2D(GL_TEXTURE_2D, 1, GL_RG32F, shadow_size, shadow_size);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
    const float border[4] = {1, 1, 1, 1};  // beyond the casters: far, lit
    glTexParameterfv(GL_TEXTURE_2D, GL_TEXTURE_BORDER_COLOR, border);
  }
  glGenFramebuffers(1, &shadow_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, shadow_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, shadow_moments, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, shadow_depth, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("StudioRenderer: the shadow map framebuffer is incomplete");
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);

  // Programs.
  using namespace shaders;  // NOLINT
  performer_program.id =
      LinkProgram({kCommon, kProject, kPerformerVertex}, {kCommon, kPerformerFragment});
  performer_program.Locate();
  textured_program.id =
      LinkProgram({kCommon, kProject, kTexturedVertex}, {kCommon, kShade, kTexturedFragment});
  textured_program.Locate();
  shadow_program.id = LinkProgram({kShadowVertex}, {kShadowFragment});
  shadow_clip_from_model = glGetUniformLocation(shadow_program.id, "clip_from_model");

  RenderStudioGbuffer();

  glGenVertexArrays(1, &performer_vao);
  glGenBuffers(1, &performer_dynamic);
  glGenBuffers(1, &performer_rest);
  glGenBuffers(1, &performer_light);
  glGenBuffers(1, &performer_ibo);
  glBindVertexArray(performer_vao);
  // Positions from the position + normal upload (normals light on the CPU).
  glBindBuffer(GL_ARRAY_BUFFER, performer_dynamic);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glBindBuffer(GL_ARRAY_BUFFER, performer_light);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 1, GL_FLOAT, GL_FALSE, sizeof(float), nullptr);
  glBindBuffer(GL_ARRAY_BUFFER, performer_rest);
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, performer_ibo);
  glBindVertexArray(0);

  // Image v down is framebuffer y up (no flip on readback), which mirrors
  // the winding: a triangle counter-clockwise seen from outside is clockwise
  // in the framebuffer when it faces the camera.
  glFrontFace(GL_CW);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  CheckGl("set-up");
}

void StudioRenderer::Impl::RenderStudioGbuffer() {
  TexturedMesh floor, walls;
  const double s = options.studio_half_size_m, h = options.wall_height_m;
  const int cells = std::max(1, static_cast<int>(std::ceil(2 * s / kStudioCellM)));
  const int high = std::max(1, static_cast<int>(std::ceil(h / kStudioCellM)));
  // The floor texture holds 8 x 8 tiles.
  const double floor_repeat = 8 * options.tile_size_m;
  {
    std::vector<float> vertices;
    std::vector<GLuint> indices;
    AddGrid({-s, 0, -s}, {2 * s, 0, 0}, {0, 0, 2 * s}, {0, 1, 0}, cells, cells,
            {-s / floor_repeat, -s / floor_repeat}, {s / floor_repeat, s / floor_repeat}, &vertices,
            &indices);
    floor = UploadTextured(vertices, indices);
  }
  {
    // Four walls facing inwards; texture 8 m x 4 m, v = 1 at the floor.
    const double wall_u = 8.0, wall_v = 4.0;
    std::vector<float> vertices;
    std::vector<GLuint> indices;
    const Eigen::Vector3d up(0, h, 0);
    const std::array<Eigen::Vector3d, 4> corners = {
        Eigen::Vector3d(-s, 0, -s), Eigen::Vector3d(s, 0, -s), Eigen::Vector3d(s, 0, s),
        Eigen::Vector3d(-s, 0, s)};
    for (int w = 0; w < 4; ++w) {
      const Eigen::Vector3d a = corners[w], b = corners[(w + 1) % 4];
      const Eigen::Vector3d along = b - a;
      const Eigen::Vector3d inward = Eigen::Vector3d(0, 1, 0).cross(along).normalized();
      // Rows from the top (v = 1 - h / wall_v) down to the floor (v = 1).
      AddGrid(a + up, along, -up, inward, cells, high, {w * 2 * s / wall_u, 1 - h / wall_v},
              {(w + 1) * 2 * s / wall_u, 1.0}, &vertices, &indices);
    }
    walls = UploadTextured(vertices, indices);
  }
  const GLuint floor_texture = MakeTexture(MakeFloorTexture(options.texture_seed, 8), true);
  const GLuint wall_texture = MakeTexture(MakeWallTexture(options.texture_seed), true);

  GLuint studio_lit = 0, studio_direct = 0, studio_offset_position = 0;
  glGenTextures(1, &studio_lit);
  glBindTexture(GL_TEXTURE_2D, studio_lit);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, atlas_width, atlas_height);
  glGenTextures(1, &studio_direct);
  glBindTexture(GL_TEXTURE_2D, studio_direct);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, atlas_width, atlas_height);
  glGenTextures(1, &studio_offset_position);
  glBindTexture(GL_TEXTURE_2D, studio_offset_position);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, atlas_width, atlas_height);
  for (GLuint texture : {studio_lit, studio_direct, studio_offset_position}) {
    glBindTexture(GL_TEXTURE_2D, texture);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }
  GLuint fbo = 0;
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, studio_lit, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, studio_direct, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2, GL_TEXTURE_2D,
                         studio_offset_position, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, atlas_depth, 0);
  const GLenum buffers[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  glDrawBuffers(3, buffers);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("StudioRenderer: the studio G-buffer framebuffer is incomplete");
  }
  Program gbuffer;
  gbuffer.id = LinkProgram({shaders::kCommon, shaders::kProject, shaders::kTexturedVertex},
                           {shaders::kCommon, shaders::kShade, shaders::kStudioGbufferFragment});
  gbuffer.Locate();
  glUseProgram(gbuffer.id);
  const Eigen::Vector3d to_light = -options.light_direction.normalized();
  glUniform3f(gbuffer.to_light, float(to_light.x()), float(to_light.y()), float(to_light.z()));
  glUniform1f(gbuffer.key_light, float(options.light_intensity));
  glUniform1f(gbuffer.ambient_light, float(options.ambient));
  glUniform1i(gbuffer.albedo, 0);
  const std::array<float, 16> identity = ToGl(Eigen::Matrix4d::Identity());
  glUniformMatrix4fv(gbuffer.world_from_model, 1, GL_FALSE, identity.data());
  glViewport(0, 0, atlas_width, atlas_height);
  glClearColor(0.05f, 0.05f, 0.05f, 0.0f);  // nothing there (above the walls): dark, unlit
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glActiveTexture(GL_TEXTURE0);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    glViewport(viewport_origin[i][0], viewport_origin[i][1], cameras[i].intrinsics.width,
               cameras[i].intrinsics.height);
    glUniform1i(gbuffer.camera_index, static_cast<GLint>(i));
    glBindTexture(GL_TEXTURE_2D, floor_texture);
    glBindVertexArray(floor.vao);
    glDrawElements(GL_TRIANGLES, floor.index_count, GL_UNSIGNED_INT, nullptr);
    glBindTexture(GL_TEXTURE_2D, wall_texture);
    glBindVertexArray(walls.vao);
    glDrawElements(GL_TRIANGLES, walls.index_count, GL_UNSIGNED_INT, nullptr);
  }
  // Keep the lit studio on the CPU side too.
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  cv::Mat lit(atlas_height, atlas_width, CV_8UC4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, atlas_width, atlas_height, GL_BGRA, GL_UNSIGNED_BYTE, lit.data);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    cv::Mat bgr;
    cv::cvtColor(lit(cv::Rect(viewport_origin[i][0], viewport_origin[i][1],
                              cameras[i].intrinsics.width, cameras[i].intrinsics.height)),
                 bgr, cv::COLOR_BGRA2BGR);
    static_studio.push_back(bgr);
  }
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const int x = viewport_origin[i][0], y = viewport_origin[i][1];
    const int width = cameras[i].intrinsics.width, height = cameras[i].intrinsics.height;
    cv::Mat direct(height, width, CV_8UC3), offset_position(height, width, CV_32FC3);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(x, y, width, height, GL_BGR, GL_UNSIGNED_BYTE, direct.data);
    glReadBuffer(GL_COLOR_ATTACHMENT2);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(x, y, width, height, GL_RGB, GL_FLOAT, offset_position.data);
    static_direct.push_back(direct);
    static_offset_position.push_back(offset_position);
  }
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteFramebuffers(1, &fbo);
  glDeleteProgram(gbuffer.id);
  DeleteTextured(&floor);
  DeleteTextured(&walls);
  glDeleteTextures(1, &floor_texture);
  glDeleteTextures(1, &wall_texture);
  const GLuint gbuffer_textures[] = {studio_lit, studio_direct, studio_offset_position};
  glDeleteTextures(3, gbuffer_textures);
  CheckGl("studio G-buffer");
}

StudioRenderer::Impl::~Impl() {
  try {
    egl.MakeCurrent();
  } catch (...) {
    return;
  }
  for (Prop& prop : props) {
    DeleteTextured(&prop.mesh);
    glDeleteTextures(1, &prop.texture);
  }
  const GLuint textures[] = {atlas_colour, atlas_depth, shadow_depth, shadow_moments};
  glDeleteTextures(4, textures);
  const GLuint buffers[] = {pack_buffer,    camera_ubo,    performer_dynamic,
                            performer_rest, performer_ibo, performer_light};
  glDeleteBuffers(6, buffers);
  glDeleteVertexArrays(1, &performer_vao);
  glDeleteFramebuffers(1, &atlas_fbo);
  glDeleteFramebuffers(1, &shadow_fbo);
  glDeleteProgram(performer_program.id);
  glDeleteProgram(textured_program.id);
  glDeleteProgram(shadow_program.id);
}

void StudioRenderer::Impl::UploadPerformer(const Vertices& posed_V, Eigen::Vector3d* lo,
                                           Eigen::Vector3d* hi) {
  const Eigen::Index n = posed_V.rows();
  performer_upload.assign(static_cast<std::size_t>(n) * 6, 0.0f);
  float* data = performer_upload.data();
  for (Eigen::Index v = 0; v < n; ++v) {
    for (int k = 0; k < 3; ++k) data[6 * v + k] = static_cast<float>(posed_V(v, k));
  }
  // Area-weighted vertex normals (outward for counter-clockwise triangles).
  face_normals.resize(static_cast<std::size_t>(performer_F.rows()));
  for (Eigen::Index f = 0; f < performer_F.rows(); ++f) {
    const int a = performer_F(f, 0), b = performer_F(f, 1), c = performer_F(f, 2);
    const Eigen::Vector3f pa(data + 6 * a), pb(data + 6 * b), pc(data + 6 * c);
    const Eigen::Vector3f normal = (pb - pa).cross(pc - pa);
    face_normals[f] = normal;
    for (int v : {a, b, c}) {
      Eigen::Map<Eigen::Vector3f>(data + 6 * v + 3) += normal;
    }
  }
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d high = -low;
  for (Eigen::Index v = 0; v < n; ++v) {
    Eigen::Map<Eigen::Vector3f> normal(data + 6 * v + 3);
    const float length = normal.norm();
    if (length > 0) normal /= length;
    low = low.cwiseMin(posed_V.row(v).transpose());
    high = high.cwiseMax(posed_V.row(v).transpose());
  }
  *lo = low;
  *hi = high;
  glBindBuffer(GL_ARRAY_BUFFER, performer_dynamic);
  glBufferSubData(GL_ARRAY_BUFFER, 0, performer_upload.size() * sizeof(float),
                  performer_upload.data());
}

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

void StudioRenderer::Impl::SetFrameUniforms(const Program& program,
                                            const Eigen::Matrix4d& shadow_from_world,
                                            bool shadows_on) const {
  glUseProgram(program.id);
  const std::array<float, 16> m = ToGl(shadow_from_world);
  glUniformMatrix4fv(program.shadow_from_world, 1, GL_FALSE, m.data());
  glUniform1i(program.albedo, 0);
  glUniform1i(program.shadow_moments, 1);
  glUniform1i(program.shadows_on, shadows_on ? 1 : 0);
  const Eigen::Vector3d to_light = -options.light_direction.normalized();
  glUniform3f(program.to_light, float(to_light.x()), float(to_light.y()), float(to_light.z()));
  glUniform1f(program.key_light, float(options.light_intensity));
  glUniform1f(program.ambient_light, float(options.ambient));
}

void StudioRenderer::Impl::Draw(bool with_performer, const FrameConditions& conditions,
                                std::vector<CameraImages>* images, const Vertices* posed_V) {
  if (!(std::isfinite(conditions.light_gain) && conditions.light_gain > 0)) {
    throw std::invalid_argument("FrameConditions: light_gain must be positive and finite");
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  const bool performer = with_performer && performer_F.rows() > 0;
  if (performer) UploadPerformer(*posed_V, &lo, &hi);
  bool any_caster = performer;
  if (with_performer) {
    for (const Prop& prop : props) {
      if (!prop.visible) continue;
      any_caster = true;
      for (Eigen::Index c = 0; c < prop.corners.rows(); ++c) {
        const Eigen::Vector3d p = prop.world_from_prop * prop.corners.row(c).transpose();
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
  }

  // Shadow pass: once per frame, shared by every view.
  Eigen::Matrix4d shadow_clip = Eigen::Matrix4d::Identity();
  if (any_caster) {
    shadow_clip = ShadowClipFromWorld(lo, hi);
    if (performer) CullPerformer(shadow_clip);
    const int size = options.shadow_map_size;
    glBindFramebuffer(GL_FRAMEBUFFER, shadow_fbo);
    glViewport(0, 0, size, size);
    glClearColor(1, 1, 0, 0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDisable(GL_CULL_FACE);
    glUseProgram(shadow_program.id);
    if (performer) {
      const std::array<float, 16> m = ToGl(shadow_clip);
      glUniformMatrix4fv(shadow_clip_from_model, 1, GL_FALSE, m.data());
      glBindVertexArray(performer_vao);
      glDrawElements(GL_TRIANGLES, 3 * drawn_count[0], GL_UNSIGNED_INT, nullptr);
    }
    for (const Prop& prop : props) {
      if (!prop.visible) continue;
      const std::array<float, 16> m = ToGl(shadow_clip * prop.world_from_prop.matrix());
      glUniformMatrix4fv(shadow_clip_from_model, 1, GL_FALSE, m.data());
      glBindVertexArray(prop.mesh.vao);
      glDrawElements(GL_TRIANGLES, prop.mesh.index_count, GL_UNSIGNED_INT, nullptr);
    }
    // Soften: a box blur, radius = softness in texels.
    const double texel_m =
        2.0 / std::min(shadow_clip.row(0).head<3>().norm(), shadow_clip.row(1).head<3>().norm()) /
        size;
    const int radius =
        std::clamp(static_cast<int>(std::lround(options.shadow_softness_m / texel_m)), 0, 12);
    shadow_blurred.create(size, size, CV_32FC2);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, size, size, GL_RG, GL_FLOAT, shadow_blurred.data);
    if (radius > 0) {
      // Edge texels repeat, as a blur with clamped taps.
      cv::blur(shadow_blurred, shadow_blurred, cv::Size(2 * radius + 1, 2 * radius + 1),
               cv::Point(-1, -1), cv::BORDER_REPLICATE);
      glBindTexture(GL_TEXTURE_2D, shadow_moments);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, size, size, GL_RG, GL_FLOAT, shadow_blurred.data);
    }
  }
  Eigen::Matrix4d to_unit = Eigen::Matrix4d::Identity();
  to_unit.topLeftCorner<3, 3>() *= 0.5;
  to_unit.topRightCorner<3, 1>().setConstant(0.5);
  const Eigen::Matrix4d shadow_from_world = to_unit * shadow_clip;
  if (any_caster) shadow_lookup = ShadowLookup(shadow_blurred, shadow_from_world.cast<float>());
  if (performer) LightPerformer();

  // Views: each cleared and drawn only inside its rectangle of the
  // performer and the props; their shadow on the studio is composed on the
  // CPU (ShadeStudioRow).
  drawn_box.assign(cameras.size(), cv::Rect());
  shadow_box.assign(cameras.size(), cv::Rect());
  for (std::size_t i = 0; i < cameras.size() && any_caster; ++i) {
    shadow_box[i] = ShadowRectangle(cameras[i], lo, hi);
    cv::Rect box = performer ? performer_box[i] : cv::Rect();
    for (const Prop& prop : props) {
      if (!prop.visible) continue;
      Eigen::Vector3d prop_lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
      Eigen::Vector3d prop_hi = -prop_lo;
      for (Eigen::Index c = 0; c < prop.corners.rows(); ++c) {
        const Eigen::Vector3d p = prop.world_from_prop * prop.corners.row(c).transpose();
        prop_lo = prop_lo.cwiseMin(p);
        prop_hi = prop_hi.cwiseMax(p);
      }
      box = Union(box, ImageRectangle(cameras[i], prop_lo, prop_hi));
    }
    drawn_box[i] = box;
  }
  glBindFramebuffer(GL_FRAMEBUFFER, atlas_fbo);
  glViewport(0, 0, atlas_width, atlas_height);
  // Alpha 0 marks "the static studio" for ReadBack; performer pixels get
  // alpha 1, everything else drawn 0.5.
  glClearColor(0, 0, 0, 0);
  glEnable(GL_SCISSOR_TEST);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const cv::Rect& box = drawn_box[i];
    if (box.empty()) continue;
    glScissor(viewport_origin[i][0] + box.x, viewport_origin[i][1] + box.y, box.width, box.height);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  }
  glDisable(GL_SCISSOR_TEST);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, shadow_moments);
  glActiveTexture(GL_TEXTURE0);
  for (const Program* program : {&performer_program, &textured_program}) {
    SetFrameUniforms(*program, shadow_from_world, any_caster);
  }
  if (performer) {
    glUseProgram(performer_program.id);
    glUniform3f(performer_program.rest_min, float(rest_min.x()), float(rest_min.y()),
                float(rest_min.z()));
    glUniform3f(performer_program.rest_max, float(rest_max.x()), float(rest_max.y()),
                float(rest_max.z()));
  }
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    glViewport(viewport_origin[i][0], viewport_origin[i][1], cameras[i].intrinsics.width,
               cameras[i].intrinsics.height);
    // Nearest first, so the studio behind the performer is depth-rejected early.
    if (performer) {
      glUseProgram(performer_program.id);
      glUniform1i(performer_program.camera_index, static_cast<GLint>(i));
      glEnable(GL_CULL_FACE);
      glBindVertexArray(performer_vao);
      glDrawElements(GL_TRIANGLES, 3 * drawn_count[i + 1], GL_UNSIGNED_INT,
                     reinterpret_cast<void*>((i + 1) * performer_F.size() * sizeof(GLuint)));
      glDisable(GL_CULL_FACE);
    }
    glUseProgram(textured_program.id);
    glUniform1i(textured_program.camera_index, static_cast<GLint>(i));
    if (with_performer) {
      for (const Prop& prop : props) {
        if (!prop.visible) continue;
        const std::array<float, 16> m = ToGl(prop.world_from_prop.matrix());
        glUniformMatrix4fv(textured_program.world_from_model, 1, GL_FALSE, m.data());
        glBindTexture(GL_TEXTURE_2D, prop.texture);
        glBindVertexArray(prop.mesh.vao);
        glDrawElements(GL_TRIANGLES, prop.mesh.index_count, GL_UNSIGNED_INT, nullptr);
      }
    }
    // llvmpipe rasterises a flushed batch on its threads while this one
    // processes the next views' vertices (else one core idles meanwhile).
    if (i % 2 == 1) glFlush();
  }
  glBindVertexArray(0);
  ReadBack(conditions, images);
  CheckGl("Render");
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
      target[c] = static_cast<uint8_t>(std::max(value, 0.0f) + 0.5f);
    }
  }
}

// One view's images from its part of the atlas (BGRA rows `step` bytes
// apart), in one pass per row: the static studio; inside the drawn
// rectangle, what was drawn over it (alpha > 0) and the silhouette (alpha
// 255); exposure (light_gain): v -> clamp(v * gain); sensor noise:
// v -> clamp(v + noise); and the BGGR mosaic. On the CPU because on llvmpipe
// a full-screen pass costs far more.
void StudioRenderer::Impl::ComposeView(const FrameConditions& conditions, std::size_t view,
                                       const uint8_t* bgra, std::size_t step,
                                       CameraImages* out) const {
  const int width = cameras[view].intrinsics.width, height = cameras[view].intrinsics.height;
  const int row_bytes = 3 * width;
  out->colour.create(height, width, CV_8UC3);
  out->silhouette.create(height, width, CV_8UC1);
  if (options.bayer) {
    out->bayer.create(height, width, CV_8UC1);
  } else {
    out->bayer.release();
  }
  const bool expose = conditions.light_gain != 1.0;
  std::array<uint8_t, 256> lut{};
  for (int v = 0; v < 256; ++v) lut[v] = cv::saturate_cast<uint8_t>(v * conditions.light_gain);
  const bool noisy = !noise_up.empty();
  const uint32_t table_span = noisy ? static_cast<uint32_t>(noise_up.size()) - row_bytes : 1;
  const uint32_t key =
      HashSeed(HashSeed(conditions.noise_seed) ^ (static_cast<uint32_t>(view) * 0x9E3779B9u));
  const cv::Rect& box = drawn_box[view];
  for (int y = 0; y < height; ++y) {
    uint8_t* row = out->colour.ptr<uint8_t>(y);
    uint8_t* silhouette = out->silhouette.ptr<uint8_t>(y);
    std::memcpy(row, static_studio[view].ptr<uint8_t>(y), row_bytes);
    ShadeStudioRow(view, y, row);
    std::memset(silhouette, 0, width);
    if (y >= box.y && y < box.y + box.height) {
      const uint8_t* drawn = bgra + y * step + 4 * static_cast<std::size_t>(box.x);
      uint8_t* target = row + 3 * box.x;
      for (int x = 0; x < box.width; ++x, drawn += 4, target += 3) {
        const uint8_t alpha = drawn[3];
        if (alpha != 0) {
          target[0] = drawn[0];
          target[1] = drawn[1];
          target[2] = drawn[2];
        }
        silhouette[box.x + x] = alpha == 255 ? 255 : 0;
      }
    }
    if (expose) {
      for (int k = 0; k < row_bytes; ++k) row[k] = lut[row[k]];
    }
    if (noisy) {
      const std::size_t start = HashSeed(key ^ static_cast<uint32_t>(y)) % table_span;
      const uint8_t* up = noise_up.data() + start;
      const uint8_t* down = noise_down.data() + start;
      int k = 0;
#if CV_SIMD128
      // u8 + and - saturate: the same as the loop below, 16 bytes at a time.
      for (; k + 16 <= row_bytes; k += 16) {
        const cv::v_uint8x16 value = cv::v_load(row + k);
        cv::v_store(row + k, (value + cv::v_load(up + k)) - cv::v_load(down + k));
      }
#endif
      for (; k < row_bytes; ++k) {  // saturating add, then subtract
        const unsigned raised = std::min(static_cast<unsigned>(row[k]) + up[k], 255u);
        row[k] = static_cast<uint8_t>(raised > down[k] ? raised - down[k] : 0u);
      }
    }
    if (options.bayer) {
      // BGGR: even rows B G B G, odd rows G R G R (channel 0 B, 1 G, 2 R).
      uint8_t* bayer = out->bayer.ptr<uint8_t>(y);
      const int first = (y % 2 == 0) ? 0 : 1, second = (y % 2 == 0) ? 1 : 2;
      for (int x = 0; x + 1 < width; x += 2) {
        bayer[x] = row[3 * x + first];
        bayer[x + 1] = row[3 * (x + 1) + second];
      }
      if (width % 2 == 1) bayer[width - 1] = row[3 * (width - 1) + first];
    }
  }
}

// One readback of the whole atlas (BGRA, through a pixel pack buffer), then
// each view split into colour (exposed, with sensor noise), silhouette
// (alpha) and the Bayer mosaic of the colour.
void StudioRenderer::Impl::ReadBack(const FrameConditions& conditions,
                                    std::vector<CameraImages>* images) {
  images->resize(cameras.size());
  glBindBuffer(GL_PIXEL_PACK_BUFFER, pack_buffer);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  // Each view's drawn rectangle, at its place in an atlas-shaped buffer.
  glPixelStorei(GL_PACK_ROW_LENGTH, atlas_width);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const cv::Rect& box = drawn_box[i];
    if (box.empty()) continue;
    const int x = viewport_origin[i][0] + box.x, y = viewport_origin[i][1] + box.y;
    glReadPixels(x, y, box.width, box.height, GL_BGRA, GL_UNSIGNED_BYTE,
                 reinterpret_cast<void*>((static_cast<std::size_t>(y) * atlas_width + x) * 4));
  }
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  const auto* atlas = static_cast<const uint8_t*>(
      glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0,
                       static_cast<GLsizeiptr>(atlas_width) * atlas_height * 4, GL_MAP_READ_BIT));
  if (atlas == nullptr) {
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    throw std::runtime_error("StudioRenderer: cannot map the readback buffer");
  }
  // Views split on two threads (the rasteriser threads are idle now).
  try {
    OnTwoThreads([&](int thread) {
      for (std::size_t i = thread; i < cameras.size(); i += 2) {
        const uint8_t* view =
            atlas + (static_cast<std::size_t>(viewport_origin[i][1]) * atlas_width +
                     viewport_origin[i][0]) *
                        4;
        ComposeView(conditions, i, view, static_cast<std::size_t>(atlas_width) * 4, &(*images)[i]);
      }
    });
  } catch (...) {
    glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    throw;
  }
  glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
}

// ---------------------------------------------------------------------------

StudioRenderer::StudioRenderer(const Calibration& rig, const StudioOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  if (rig.cameras.empty()) throw std::invalid_argument("StudioRenderer: the rig has no cameras");
  if (rig.cameras.size() > static_cast<std::size_t>(kMaxCameras)) {
    throw std::invalid_argument("StudioRenderer: at most 64 cameras");
  }
  for (const Camera& camera : rig.cameras) {
    const CameraIntrinsics& in = camera.intrinsics;
    if (in.width <= 0 || in.height <= 0 || in.width > 8192 || in.height > 8192 ||
        !(in.fx > 0 && in.fy > 0)) {
      throw InputError("camera " + camera.name + ": unusable intrinsics for rendering");
    }
  }
  impl_ = std::make_unique<Impl>(rig, options);
}

StudioRenderer::~StudioRenderer() = default;
StudioRenderer::StudioRenderer(StudioRenderer&&) noexcept = default;
StudioRenderer& StudioRenderer::operator=(StudioRenderer&&) noexcept = default;

void StudioRenderer::SetPerformer(const Triangles& F, const Vertices& rest_V) {
  if (!impl_) throw std::logic_error("StudioRenderer: used after move");
  const Eigen::Index n = rest_V.rows();
  if (n == 0 || F.rows() == 0) throw std::invalid_argument("SetPerformer: empty mesh");
  if (F.minCoeff() < 0 || F.maxCoeff() >= n) {
    throw std::invalid_argument("SetPerformer: triangle index out of range");
  }
  if (!rest_V.allFinite()) throw std::invalid_argument("SetPerformer: rest_V not finite");
  Impl& impl = *impl_;
  impl.egl.MakeCurrent();
  impl.performer_F = F;
  impl.performer_vertices = n;
  impl.rest_min = rest_V.colwise().minCoeff().transpose();
  impl.rest_max = rest_V.colwise().maxCoeff().transpose();
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> rest = rest_V.cast<float>();
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, impl.performer_rest);
  glBufferData(GL_ARRAY_BUFFER, rest.size() * sizeof(float), rest.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, impl.performer_dynamic);
  glBufferData(GL_ARRAY_BUFFER, n * 6 * sizeof(float), nullptr, GL_STREAM_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, impl.performer_light);
  glBufferData(GL_ARRAY_BUFFER, n * sizeof(float), nullptr, GL_STREAM_DRAW);
  glBindVertexArray(impl.performer_vao);
  // Room for the shadow pass's and each view's culled triangles.
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, (impl.cameras.size() + 1) * F.size() * sizeof(GLuint),
               nullptr, GL_DYNAMIC_DRAW);
  glBindVertexArray(0);
  CheckGl("SetPerformer");
}

int StudioRenderer::AddProp(const Mesh& mesh, const Eigen::Matrix<double, Eigen::Dynamic, 2>& uv,
                            const cv::Mat& texture_bgr) {
  if (!impl_) throw std::logic_error("StudioRenderer: used after move");
  const Eigen::Index n = mesh.V.rows();
  if (n == 0 || mesh.F.rows() == 0) throw std::invalid_argument("AddProp: empty mesh");
  if (uv.rows() != n) throw std::invalid_argument("AddProp: uv must have one row per vertex");
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= n) {
    throw std::invalid_argument("AddProp: triangle index out of range");
  }
  if (texture_bgr.empty() || texture_bgr.type() != CV_8UC3) {
    throw std::invalid_argument("AddProp: texture_bgr must be a non-empty CV_8UC3 image");
  }
  Impl& impl = *impl_;
  impl.egl.MakeCurrent();
  // Area-weighted vertex normals in the prop frame.
  Vertices normals = Vertices::Zero(n, 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::RowVector3d normal = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) normals.row(mesh.F(f, k)) += normal;
  }
  std::vector<float> vertices;
  vertices.reserve(n * 8);
  for (Eigen::Index v = 0; v < n; ++v) {
    const Eigen::RowVector3d normal = normals.row(v).normalized();
    for (double x : {mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2), normal.x(), normal.y(), normal.z(),
                     uv(v, 0), uv(v, 1)}) {
      vertices.push_back(static_cast<float>(x));
    }
  }
  std::vector<GLuint> indices(mesh.F.data(), mesh.F.data() + mesh.F.size());
  glBindVertexArray(0);
  Prop prop;
  prop.mesh = UploadTextured(vertices, indices);
  prop.texture = MakeTexture(texture_bgr, false);
  const Eigen::Vector3d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
  prop.corners.resize(8, 3);
  for (int c = 0; c < 8; ++c) {
    prop.corners.row(c) << ((c & 1) ? hi.x() : lo.x()), ((c & 2) ? hi.y() : lo.y()),
        ((c & 4) ? hi.z() : lo.z());
  }
  impl.props.push_back(std::move(prop));
  CheckGl("AddProp");
  return static_cast<int>(impl.props.size()) - 1;
}

void StudioRenderer::SetPropPose(int prop, const Eigen::Isometry3d& world_from_prop, bool visible) {
  if (!impl_) throw std::logic_error("StudioRenderer: used after move");
  if (prop < 0 || prop >= static_cast<int>(impl_->props.size())) {
    throw std::out_of_range("SetPropPose: no prop " + std::to_string(prop));
  }
  if (!world_from_prop.matrix().allFinite()) {
    throw std::invalid_argument("SetPropPose: pose not finite");
  }
  impl_->props[prop].world_from_prop = world_from_prop;
  impl_->props[prop].visible = visible;
}

void StudioRenderer::Render(const Vertices& posed_V, const FrameConditions& conditions,
                            std::vector<CameraImages>* images) {
  if (!impl_) throw std::logic_error("StudioRenderer: used after move");
  if (impl_->performer_F.rows() > 0 && posed_V.rows() != impl_->performer_vertices) {
    throw std::invalid_argument("Render: posed_V has " + std::to_string(posed_V.rows()) +
                                " vertices, the performer " +
                                std::to_string(impl_->performer_vertices));
  }
  if (!posed_V.allFinite()) throw std::invalid_argument("Render: posed_V not finite");
  impl_->egl.MakeCurrent();
  impl_->Draw(true, conditions, images, &posed_V);
}

void StudioRenderer::RenderBackground(const FrameConditions& conditions,
                                      std::vector<CameraImages>* images) {
  if (!impl_) throw std::logic_error("StudioRenderer: used after move");
  impl_->egl.MakeCurrent();
  impl_->Draw(false, conditions, images, nullptr);
}

std::string StudioRenderer::DeviceDescription() const {
  if (!impl_) return "";
  impl_->egl.MakeCurrent();
  auto text = [](GLenum name) {
    const GLubyte* s = glGetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return text(GL_RENDERER) + " | " + text(GL_VERSION);
}

bool HeadlessOpenGlAvailable(std::string* why) {
  // Asked once per process: creating a context takes a while.
  static const std::string reason = [] {
    try {
      EglContext context;
    } catch (const std::exception& error) {
      return std::string(error.what());
    }
    return std::string();
  }();
  if (why) *why = reason;
  return reason.empty();
}

}  // namespace scanimate::sim
