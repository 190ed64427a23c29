// The static studio: floor and walls tessellated, their procedural (seeded)
// textures, and the G-buffer drawn of them once per rig.
#include "studio_textures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "gl_helpers.h"
#include "renderer_impl.h"
#include "studio_shaders.h"

namespace scanimate::sim {
namespace internal {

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

}  // namespace internal

namespace {
constexpr double kStudioCellM = 0.25;  // studio tessellation (lens distortion is per vertex)
}  // namespace

using namespace gl;        // NOLINT: the GL entry points
using namespace internal;  // NOLINT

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
      const Eigen::Vector3d& a = corners[w];
      const Eigen::Vector3d& b = corners[(w + 1) % 4];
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

}  // namespace scanimate::sim
