#pragma once
// Internal: the static studio's geometry and procedural textures
// (StudioRenderer::Impl::RenderStudioGbuffer draws them, studio_textures.cc).
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "gl_functions.h"

namespace scanimate::sim::internal {

// A rectangle of the studio, `nu` x `nv` cells: corner + a*u + b*v, u and v in
// [0,1], normal n, texture coordinates (u * tu, v * tv) (+ offset).
void AddGrid(const Eigen::Vector3d& corner, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
             const Eigen::Vector3d& n, int nu, int nv, const Eigen::Vector2d& uv0,
             const Eigen::Vector2d& uv1, std::vector<float>* vertices,
             std::vector<GLuint>* indices);

// Floor: square tiles, `tiles` x `tiles` per texture, grout lines, per-tile
// tone, fine speckle.
cv::Mat MakeFloorTexture(uint32_t seed, int tiles);

// Walls: painted panels with soft blotches, panel seams, a skirting board at
// the bottom (v = 1 is the floor) and a few coloured posters.
cv::Mat MakeWallTexture(uint32_t seed);

}  // namespace scanimate::sim::internal
