#pragma once
// The docs' picture of retargeting quality (docs/retarget.md): one frame of
// a simulated performer, rendered side by side as the paper's method, with
// position constraints, and the ground truth, by the studio renderer
// (sim/renderer.h, headless EGL) from one camera beside the performer.
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::retarget::bench {

struct PicturePanel {
  std::string caption;  // drawn at the top of the panel
  Vertices posed;       // #V by 3 of the shared rest mesh
};

// Writes the panels left to right into `path` (PNG or JPEG by extension).
// rest: the performer's rest mesh (its connectivity and its texture
// coordinates, as the renderer derives them). Every panel is shifted by the
// same offset, which puts the last panel's (the truth's) centroid over the
// origin, and seen by the same camera, from the side of the stride; the
// last panel's outline is drawn in white over the others. JPEG at quality 88.
// Throws std::runtime_error when no headless OpenGL is available.
void WritePicture(const Mesh& rest, const std::vector<PicturePanel>& panels,
                  const std::filesystem::path& path);

}  // namespace scanimate::retarget::bench
