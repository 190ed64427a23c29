// StudioRenderer: options, set-up and tear-down of the GL state, and each
// frame's order of work (Draw). The parts are in gl_helpers, studio_textures,
// projection (and culling), shadows and composition; docs/renderer.md.
#include "scanimate/sim/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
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
#include <opencv2/imgproc.hpp>

#include "egl_context.h"
#include "gl_helpers.h"
#include "projection.h"
#include "renderer_impl.h"
#include "scanimate/core/error.h"
#include "shadows.h"
#include "studio_shaders.h"

namespace scanimate::sim {
namespace internal {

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

}  // namespace internal

namespace {

using namespace gl;        // NOLINT: the GL entry points
using namespace internal;  // NOLINT

constexpr int kMaxCameras = 64;

// The smallest rectangle holding both (an empty one holds nothing).
cv::Rect Union(const cv::Rect& a, const cv::Rect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return a | b;
}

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
