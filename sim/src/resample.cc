// Clips at another frame rate: Resample.
#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace scanimate::sim {
using tracking::DofKind;
using tracking::Dofs;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::PoseVector;

MotionClip Resample(const MotionClip& clip, double fps) {
  if (!(fps > 0.0) || !std::isfinite(fps)) throw std::invalid_argument("Resample: fps must be > 0");
  if (!(clip.fps > 0.0)) throw std::invalid_argument("Resample: the clip's fps must be > 0");
  MotionClip out;
  out.fps = fps;
  out.shape = clip.shape;
  if (clip.poses.empty()) return out;
  // Unwrap the angles.
  std::vector<PoseVector> poses = clip.poses;
  const auto& dofs = Dofs();
  for (std::size_t f = 1; f < poses.size(); ++f) {
    for (int d = 0; d < kNumDofs; ++d) {
      if (dofs[d].kind != DofKind::kRotation) continue;
      const double step = poses[f][d] - poses[f - 1][d];
      poses[f][d] -= 2.0 * std::numbers::pi * std::round(step / (2.0 * std::numbers::pi));
    }
  }
  const double duration = clip.Duration();
  const int count = static_cast<int>(std::floor(duration * fps + 1e-9)) + 1;
  for (int k = 0; k < count; ++k) {
    const double u = std::min(k / fps * clip.fps, static_cast<double>(poses.size() - 1));
    const int i = std::min(static_cast<int>(std::floor(u)), static_cast<int>(poses.size()) - 1);
    const int j = std::min(i + 1, static_cast<int>(poses.size()) - 1);
    const double w = u - i;
    out.poses.push_back((1.0 - w) * poses[i] + w * poses[j]);
  }
  return out;
}

}  // namespace scanimate::sim
