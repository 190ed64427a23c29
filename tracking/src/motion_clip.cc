#include "scanimate/tracking/motion_clip.h"

#include <numbers>
#include <stdexcept>
#include <utility>

namespace scanimate::tracking {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// A bone no other bone hangs from (head, hands, feet): its far end is a BVH
// End Site.
bool IsLeaf(int bone) {
  for (int child = 0; child < kNumBones; ++child) {
    if (kBoneParent[child] == bone) return false;
  }
  return true;
}

}  // namespace

double MotionClip::Duration() const {
  return poses.size() < 2 ? 0.0 : static_cast<double>(poses.size() - 1) / fps;
}

BvhMotion TemplateMotionToBvh(const MotionClip& clip) {
  if (!(clip.fps > 0.0)) throw std::invalid_argument("TemplateMotionToBvh: fps must be > 0");
  const Skeleton skeleton(clip.shape);
  const auto& dofs = Dofs();
  BvhMotion motion;
  motion.frame_time = 1.0 / clip.fps;
  // Per channel: the degree of freedom it shows and its sign (0: a padding
  // channel, always zero).
  std::vector<std::pair<int, double>> sources;
  int channel = 0;
  for (int bone = 0; bone < kNumBones; ++bone) {
    BvhJoint joint;
    joint.name = JointName(bone);
    joint.parent = kBoneParent[bone];
    joint.offset = skeleton.offsets()[bone];
    joint.first_channel = channel;
    bool used[3] = {false, false, false};
    for (int d = FirstDof(bone); d < FirstDof(bone) + NumDofs(bone); ++d) {
      Eigen::Index axis;
      dofs[d].axis.cwiseAbs().maxCoeff(&axis);
      const double sign = dofs[d].axis[axis] > 0 ? 1.0 : -1.0;
      const int offset = dofs[d].kind == DofKind::kTranslation ? 0 : 3;
      joint.channels.push_back(static_cast<BvhChannel>(offset + axis));
      sources.emplace_back(d, dofs[d].kind == DofKind::kTranslation ? sign : sign * kRadToDeg);
      if (dofs[d].kind == DofKind::kRotation) used[axis] = true;
    }
    for (int axis = 0; axis < 3; ++axis) {
      if (used[axis]) continue;
      joint.channels.push_back(static_cast<BvhChannel>(3 + axis));
      sources.emplace_back(-1, 0.0);
    }
    channel += static_cast<int>(joint.channels.size());
    if (IsLeaf(bone)) {
      joint.has_end_site = true;
      joint.end_offset = skeleton.end_offsets()[bone];
    }
    motion.joints.push_back(std::move(joint));
  }
  motion.frames.resize(static_cast<Eigen::Index>(clip.poses.size()), channel);
  for (std::size_t f = 0; f < clip.poses.size(); ++f) {
    for (int c = 0; c < channel; ++c) {
      const auto [dof, factor] = sources[c];
      motion.frames(static_cast<Eigen::Index>(f), c) = dof < 0 ? 0.0 : factor * clip.poses[f][dof];
    }
  }
  return motion;
}

}  // namespace scanimate::tracking
