// The fit of the template skeleton to every frame of a mapped BVH clip: ImportBvh.
#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "motion_internal.h"
#include "pose_fit.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
using internal::B;
using internal::ComputePlacement;
using internal::kLeafBones;
using internal::Placement;
using tracking::Bone;
using tracking::BoneName;
using tracking::BvhMotion;
using tracking::DofKind;
using tracking::Dofs;
using tracking::FirstDof;
using tracking::kBoneParent;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::PoseVector;
using tracking::Skeleton;
using tracking::TPose;

MotionClip ImportBvh(const BvhMotion& motion, const BvhMapping& mapping,
                     const BvhImportOptions& options) {
  const Placement placement = ComputePlacement(motion, mapping, options);
  const std::vector<MappedFrame> frames = MapBvhToTemplateWorld(motion, mapping, options);
  MotionClip clip;
  clip.fps = 1.0 / motion.frame_time;
  clip.shape = placement.shape;
  const Skeleton skeleton(clip.shape);

  internal::PoseFitter fitter(clip.shape);
  const auto& dofs = Dofs();
  for (int d = 0; d < kNumDofs; ++d) {
    if (options.clamp_to_limits && dofs[d].kind == DofKind::kRotation) {
      fitter.lower[d] = dofs[d].lower;
      fitter.upper[d] = dofs[d].upper;
    }
  }
  const int E = kNumBones;
  // A limb bent this much (sine of the angle) has its hinge axis fully weighted.
  const double kFullBend = std::sin(20.0 * std::numbers::pi / 180.0);
  struct Pair {
    int from, to;
  };
  const std::vector<Pair> pairs = {
      {B(Bone::kRightThigh), B(Bone::kLeftThigh)},
      {B(Bone::kLeftThigh), B(Bone::kAbdomen)},
      {B(Bone::kRightThigh), B(Bone::kAbdomen)},
      {B(Bone::kAbdomen), B(Bone::kChest)},
      {B(Bone::kChest), B(Bone::kHead)},
      {B(Bone::kRightUpperArm), B(Bone::kLeftUpperArm)},
      {B(Bone::kHead), E + B(Bone::kHead)},
      {B(Bone::kLeftUpperArm), B(Bone::kLeftForearm)},
      {B(Bone::kLeftForearm), B(Bone::kLeftHand)},
      {B(Bone::kLeftHand), E + B(Bone::kLeftHand)},
      {B(Bone::kRightUpperArm), B(Bone::kRightForearm)},
      {B(Bone::kRightForearm), B(Bone::kRightHand)},
      {B(Bone::kRightHand), E + B(Bone::kRightHand)},
      {B(Bone::kLeftThigh), B(Bone::kLeftShank)},
      {B(Bone::kLeftShank), B(Bone::kLeftFoot)},
      {B(Bone::kLeftFoot), E + B(Bone::kLeftFoot)},
      {B(Bone::kRightThigh), B(Bone::kRightShank)},
      {B(Bone::kRightShank), B(Bone::kRightFoot)},
      {B(Bone::kRightFoot), E + B(Bone::kRightFoot)},
  };
  std::vector<int> position_points;
  for (int bone = 1; bone < kNumBones; ++bone) position_points.push_back(bone);
  for (int bone : kLeafBones) position_points.push_back(E + bone);

  PoseVector pose = TPose();
  for (int f = 0; f < motion.NumFrames(); ++f) {
    const MappedFrame& target = frames[f];
    fitter.directions.clear();
    for (const Pair& pair : pairs) {
      const Eigen::Vector3d v = target[pair.to] - target[pair.from];
      if (v.norm() < 1e-9) {
        throw InputError("BVH import: frame " + std::to_string(f) + ": the BVH points for " +
                         std::string(BoneName(pair.from % E)) + " coincide (a bone of no length)");
      }
      // Hands and feet have two degrees of freedom and no twist below them:
      // where their direction and the limb's position disagree, the limb wins.
      const bool extremity = pair.to >= E;
      fitter.directions.push_back({pair.from, pair.to, v.normalized(), extremity ? 0.3 : 1.0});
    }
    // The hinges' axes: the normal of the plane of the two limb segments,
    // weighted by how much the limb bends (none when straight).
    fitter.axes.clear();
    for (Bone hinge :
         {Bone::kLeftForearm, Bone::kRightForearm, Bone::kLeftShank, Bone::kRightShank}) {
      const int lower = B(hinge);
      const int upper = kBoneParent[lower];
      const int next = lower + 1;  // hand or foot
      const Eigen::Vector3d a = (target[lower] - target[upper]).normalized();
      const Eigen::Vector3d b = (target[next] - target[lower]).normalized();
      const Eigen::Vector3d normal = a.cross(b);
      const double bend = normal.norm();
      if (bend < 1e-3) continue;
      const Eigen::Vector3d axis = dofs[FirstDof(lower)].axis;
      fitter.axes.push_back({upper, axis, normal / bend, 0.5 * std::min(1.0, bend / kFullBend)});
    }
    fitter.positions.clear();
    for (int point : position_points) {
      const bool hip = point == B(Bone::kLeftThigh) || point == B(Bone::kRightThigh);
      const bool wrist_or_ankle = point == B(Bone::kLeftHand) || point == B(Bone::kRightHand) ||
                                  point == B(Bone::kLeftFoot) || point == B(Bone::kRightFoot);
      fitter.positions.push_back({point, target[point], hip ? 10.0 : wrist_or_ankle ? 5.0 : 2.0});
    }
    if (f == 0) {
      // Start: facing along the hips, standing over them; try the arms up
      // (T-pose) and down, keep the better.
      const Eigen::Vector3d left = target[B(Bone::kLeftThigh)] - target[B(Bone::kRightThigh)];
      PoseVector start = TPose();
      start[3] = std::atan2(-left.z(), left.x());
      const Eigen::Vector3d hips =
          0.5 * (target[B(Bone::kLeftThigh)] + target[B(Bone::kRightThigh)]);
      start.head<3>() =
          hips + Eigen::Vector3d(0, clip.shape.hip_drop - clip.shape.PelvisHeight(), 0);
      fitter.prior_weight.setZero();
      double best = std::numeric_limits<double>::infinity();
      for (double arms_down_deg : {0.0, 80.0}) {
        PoseVector candidate = start;
        candidate[FirstDof(B(Bone::kLeftUpperArm))] = -arms_down_deg * std::numbers::pi / 180.0;
        candidate[FirstDof(B(Bone::kRightUpperArm))] = -arms_down_deg * std::numbers::pi / 180.0;
        const double cost = fitter.Fit(&candidate);
        if (cost < best) {
          best = cost;
          pose = candidate;
        }
      }
    }
    fitter.prior = pose;
    for (int d = 0; d < kNumDofs; ++d)
      fitter.prior_weight[d] = dofs[d].kind == DofKind::kRotation ? options.smoothness : 0.0;
    fitter.Fit(&pose);
    if (!pose.allFinite())
      throw InputError("BVH import: frame " + std::to_string(f) + ": the fit diverged");
    clip.poses.push_back(pose);
  }
  return clip;
}

}  // namespace scanimate::sim
