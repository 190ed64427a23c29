#pragma once
// The headless studio renderer: every camera of a rig sees the performer
// (a posed mesh with a clothing-like texture), optional textured props (e.g.
// a calibration board) and a static textured studio (floor and walls) under
// one directional key light with soft shadows, with lens distortion exactly
// as Camera::Project at the vertices, sensor noise and exposure changes.
//
// OpenGL 4.5 core through EGL on Mesa's surfaceless platform (no display, no
// window): llvmpipe on a CPU-only machine, the GPU on a rig. All views of a
// frame are drawn into one atlas framebuffer and read back at once.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/mesh.h"

namespace scanimate::sim {

struct StudioOptions {
  double studio_half_size_m = 5.0;  // floor [-s, s]^2 at y = 0, walls on its four sides
  double wall_height_m = 4.0;       //
  double tile_size_m = 0.5;         // square floor tiles
  uint32_t texture_seed = 1;        // floor/wall texture variation
  Eigen::Vector3d light_direction{-0.35, -1.0, -0.45};  // towards which the key light shines
  double light_intensity = 0.75;                        // key light (directional), times albedo
  double ambient = 0.35;                                // uniform ambient light, times albedo
  double sensor_noise_sigma = 2.0;  // Gaussian sensor noise in 8-bit levels (0 = none)
  double shadow_softness_m = 0.04;  // shadow edge blur (variance shadow map, box-filtered)
  int shadow_map_size = 256;  // texels per side, fitted to the shadow casters every frame
  bool bayer = false;               // also produce the BGGR mosaic of every colour image
  // Skip the performer's triangles that hold no pixel centre (no texel centre
  // of the shadow map, and those facing away from the light, in the shadow
  // pass): the same images with less work per frame. False draws every
  // triangle into the shadow map and every front face into the views.
  bool cull_small_triangles = true;
  bool IsValid(std::string* why) const;
};

struct FrameConditions {
  double light_gain = 1.0;  // exposure flicker / lighting change: scales all light (> 0)
  uint32_t noise_seed = 0;  // sensor noise pattern (same seed, same noise)
};

struct CameraImages {
  cv::Mat colour;      // CV_8UC3 BGR, height x width of the camera
  cv::Mat silhouette;  // CV_8UC1: 255 where the performer is the nearest surface
                       // (ground truth, no noise), else 0
  cv::Mat bayer;       // CV_8UC1 BGGR mosaic of `colour` when StudioOptions::bayer
                       // (even rows B G B G ..., odd rows G R G R ...), else empty
};

// Renders every camera of a rig. Needs an EGL display with OpenGL 4.5; throws
// std::runtime_error with a readable message when none can be created. One
// renderer owns one GL context; use it from one thread at a time.
class StudioRenderer {
 public:
  // Throws std::invalid_argument when `options` are not valid or the rig is
  // empty, InputError when a camera's intrinsics are unusable.
  StudioRenderer(const Calibration& rig, const StudioOptions& options);
  ~StudioRenderer();
  StudioRenderer(StudioRenderer&&) noexcept;
  StudioRenderer& operator=(StudioRenderer&&) noexcept;
  StudioRenderer(const StudioRenderer&) = delete;
  StudioRenderer& operator=(const StudioRenderer&) = delete;

  // The performer: its connectivity (F #F x 3, counter-clockwise seen from
  // outside; back faces are culled) and rest-pose positions (rest_V #V x 3).
  // The clothing texture is a function of the rest position (height bands
  // over the rest pose's bounding box: skin above the neck and far out to the
  // sides (hands of a T-pose), shirt, trousers, shoes), so it sticks to the
  // body as it moves.
  void SetPerformer(const Triangles& F, const Vertices& rest_V);

  // A textured rigid prop: mesh in its own frame, uv #V x 2 (u right, v down,
  // (0,0) the top-left corner of texture_bgr), texture CV_8UC3. Lit on both
  // sides, never culled, hidden until SetPropPose. Returns its index.
  int AddProp(const Mesh& mesh, const Eigen::Matrix<double, Eigen::Dynamic, 2>& uv,
              const cv::Mat& texture_bgr);
  void SetPropPose(int prop, const Eigen::Isometry3d& world_from_prop, bool visible);

  // Renders every camera (images resized to the rig's cameras, in their
  // order): the performer posed at posed_V (#V x 3, SetPerformer's
  // connectivity), visible props, the studio. Normals are recomputed from
  // posed_V.
  void Render(const Vertices& posed_V, const FrameConditions& conditions,
              std::vector<CameraImages>* images);

  // The empty studio (background plates): no performer, no props.
  void RenderBackground(const FrameConditions& conditions, std::vector<CameraImages>* images);

  // "llvmpipe (LLVM 15.0.6, 256 bits) | 4.5 (Core Profile) Mesa 22.3.6", say.
  std::string DeviceDescription() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// True when an EGL display with an OpenGL 4.5 context can be created here;
// otherwise false with the reason (tests skip on it).
bool HeadlessOpenGlAvailable(std::string* why);

}  // namespace scanimate::sim
