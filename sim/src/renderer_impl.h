#pragma once
// Internal: StudioRenderer's state (Impl), shared by the files that implement
// it: renderer.cc (set-up, Draw), studio_textures.cc (the static studio),
// projection.cc (culling), shadows.cc and composition.cc (the images).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "egl_context.h"
#include "gl_helpers.h"
#include "projection.h"
#include "scanimate/sim/renderer.h"
#include "shadows.h"

namespace scanimate::sim {
namespace internal {

// work(1) on a helper thread and work(0) on this one; the first failure of
// either is rethrown here once both are done.
void OnTwoThreads(const std::function<void(int)>& work);

struct Prop {
  TexturedMesh mesh;
  GLuint texture = 0;
  Eigen::Isometry3d world_from_prop = Eigen::Isometry3d::Identity();
  bool visible = false;
  Eigen::Matrix<double, Eigen::Dynamic, 3> corners;  // bounding box corners, prop frame
};

}  // namespace internal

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
  internal::Program performer_program, textured_program, shadow_program;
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
  internal::ShadowLookup shadow_lookup;  // this frame's, over shadow_blurred
  // What the shaders know of each camera, as the CPU projects with it.
  std::vector<internal::CameraBlock> camera_blocks;
  std::vector<float> projected[2];  // CullPerformer's scratch, u then v, per thread
  Eigen::Vector3d rest_min = Eigen::Vector3d::Zero(), rest_max = Eigen::Vector3d::Zero();
  std::vector<internal::Prop> props;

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
  void SetFrameUniforms(const internal::Program& program, const Eigen::Matrix4d& shadow_from_world,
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

}  // namespace scanimate::sim
