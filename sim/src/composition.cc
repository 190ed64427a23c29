// Each frame's images on the CPU: the atlas read back once, each view
// composed over the static studio, exposed, noised and mosaicked.
#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <opencv2/core/hal/intrin.hpp>

#include "renderer_impl.h"

namespace scanimate::sim {
namespace {

uint32_t HashSeed(uint32_t v) {  // PCG output permutation
  const uint32_t state = v * 747796405u + 2891336453u;
  const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

}  // namespace

using namespace gl;        // NOLINT: the GL entry points
using namespace internal;  // NOLINT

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

}  // namespace scanimate::sim
