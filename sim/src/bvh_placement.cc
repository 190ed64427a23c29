// Where the mapped BVH points land in the template world: scale, axes, floor
// and start (ComputePlacement), BvhBodyShape, MapBvhToTemplateWorld.
#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "motion_internal.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
using internal::B;
using internal::ComputePlacement;
using internal::DefaultEnd;
using internal::kLeafBones;
using internal::Placement;
using tracking::BodyShape;
using tracking::Bone;
using tracking::BoneName;
using tracking::BvhJointPositions;
using tracking::BvhMotion;
using tracking::BvhRestPositions;
using tracking::BvhStandingHeight;
using tracking::BvhUpAxis;
using tracking::JointName;
using tracking::kNumBones;

namespace {

// Index into BvhJointPositions of a mapped point; throws when it is missing.
int PointIndex(const BvhMotion& motion, const BvhPoint& point, std::string_view role) {
  const int joint = motion.FindJoint(point.joint);
  if (joint < 0)
    throw InputError("BVH mapping: " + std::string(role) + " is mapped to '" + point.joint +
                     "', which is not a joint of the BVH");
  if (!point.end_site) return joint;
  const int index = motion.EndSiteIndex(joint);
  if (index < 0)
    throw InputError("BVH mapping: " + std::string(role) + " is mapped to the End Site of '" +
                     point.joint + "', which has none");
  return index;
}

// ---------------------------------------------------------------- placement

std::array<int, 2 * kNumBones> ResolvePoints(const BvhMotion& motion, const BvhMapping& mapping) {
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  std::array<int, 2 * kNumBones> index;
  index.fill(-1);
  for (int bone = 0; bone < kNumBones; ++bone) {
    index[bone] = PointIndex(motion, {mapping.bvh_joint_for_bone[bone], false}, JointName(bone));
  }
  for (int bone : kLeafBones) {
    BvhPoint end = mapping.bvh_end_for_bone[bone];
    if (end.joint.empty()) end = DefaultEnd(motion, rest, index[bone]);
    if (end.joint.empty()) {
      throw InputError("BVH mapping: no end point for the " + std::string(BoneName(bone)) +
                       " (joint '" + mapping.bvh_joint_for_bone[bone] +
                       "' has no End Site below it)");
    }
    index[kNumBones + bone] = PointIndex(motion, end, std::string(BoneName(bone)) + " end");
  }
  return index;
}

double Average(double a, double b) { return 0.5 * (a + b); }

}  // namespace

namespace internal {

Placement ComputePlacement(const BvhMotion& motion, const BvhMapping& mapping,
                           const BvhImportOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  Placement placement;
  placement.point_index = ResolvePoints(motion, mapping);
  const auto& idx = placement.point_index;
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  const Eigen::Vector3d up = BvhUpAxis(motion);
  auto P = [&](int point) { return rest[idx[point]]; };

  Eigen::Vector3d left = P(B(Bone::kLeftThigh)) - P(B(Bone::kRightThigh));
  left -= left.dot(up) * up;
  if (left.norm() < 1e-9) {
    left = P(B(Bone::kLeftUpperArm)) - P(B(Bone::kRightUpperArm));
    left -= left.dot(up) * up;
  }
  if (left.norm() < 1e-9)
    throw InputError("BVH rest pose: the left and right hips (and shoulders) coincide");
  left.normalize();
  const Eigen::Vector3d forward = left.cross(up);
  placement.world_from_file.row(0) = left.transpose();
  placement.world_from_file.row(1) = up.transpose();
  placement.world_from_file.row(2) = forward.transpose();

  // Rest pose in the template's axes, file units.
  std::array<Eigen::Vector3d, 2 * kNumBones> q;
  for (int p = 0; p < 2 * kNumBones; ++p)
    q[p] = idx[p] >= 0 ? Eigen::Vector3d(placement.world_from_file * rest[idx[p]])
                       : Eigen::Vector3d::Zero();
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : rest) lowest = std::min(lowest, p.dot(up));
  const double height = BvhStandingHeight(motion);
  const double top = lowest + height;
  const double min_length = 0.01 * height;
  auto length = [&](int a, int b) { return (q[a] - q[b]).norm(); };
  auto at_least = [&](double value) { return std::max(value, min_length); };
  const int E = kNumBones;

  BodyShape raw;
  raw.thigh_length = at_least(Average(length(B(Bone::kLeftThigh), B(Bone::kLeftShank)),
                                      length(B(Bone::kRightThigh), B(Bone::kRightShank))));
  raw.shank_length = at_least(Average(length(B(Bone::kLeftShank), B(Bone::kLeftFoot)),
                                      length(B(Bone::kRightShank), B(Bone::kRightFoot))));
  // The floor and the ankle height from the clip (rest poses often hold the
  // feet level with the ankles, and capture floors are not level across the
  // volume: 3 cm over the 5 m of 12_03). A frame's sole sample is, over the
  // feet whose ankle moves slower than 0.15 heights/s, the lowest of its toe
  // end and its ankle less the ankle height; the floor of a frame is the
  // Gaussian (0.25 s) average of the samples around it, frames far from any
  // taking the nearest estimate (a clip without any: the 5th percentile of
  // its lower toe ends). The ankle height is the 5th percentile of the
  // ankles' height above the floor (a flat foot in stance). Three rounds:
  // toes only, then with the ankles, then without samples more than 1% of
  // the height above the previous floor. The foot keeps the BVH's
  // ankle-to-toe distance.
  const int num_frames = std::max(motion.NumFrames(), 1);
  struct FootSample {
    double toe, ankle;
    bool slow;
  };
  std::vector<std::array<FootSample, 2>> feet(num_frames);
  std::vector<double> lower_toe(num_frames);
  Eigen::Vector3d previous_ankles[2];
  for (int f = 0; f < num_frames; ++f) {
    const std::vector<Eigen::Vector3d> points =
        BvhJointPositions(motion, motion.NumFrames() > 0 ? f : -1);
    auto aligned = [&](int point) {
      return Eigen::Vector3d(placement.world_from_file * points[idx[point]]);
    };
    for (int side = 0; side < 2; ++side) {
      const int foot = side == 0 ? B(Bone::kLeftFoot) : B(Bone::kRightFoot);
      const Eigen::Vector3d ankle = aligned(foot);
      feet[f][side] = {
          aligned(E + foot).y(), ankle.y(),
          f > 0 && (ankle - previous_ankles[side]).norm() / motion.frame_time < 0.15 * height};
      previous_ankles[side] = ankle;
    }
    lower_toe[f] = std::min(feet[f][0].toe, feet[f][1].toe);
    if (f == 0) {
      placement.start = 0.5 * (aligned(B(Bone::kLeftThigh)) + aligned(B(Bone::kRightThigh)));
    }
  }
  auto percentile = [](std::vector<double> values, double fraction) {
    std::sort(values.begin(), values.end());
    return values[static_cast<std::size_t>(fraction * static_cast<double>(values.size() - 1))];
  };
  placement.floor_by_frame.assign(num_frames, percentile(lower_toe, 0.05));
  double ankle_height = std::numeric_limits<double>::infinity();
  auto estimate_ankle_height = [&] {
    std::vector<double> heights;
    for (int f = 0; f < num_frames; ++f) {
      for (const FootSample& foot : feet[f])
        heights.push_back(foot.ankle - placement.floor_by_frame[f]);
    }
    return percentile(heights, 0.05);
  };
  const double sigma = 0.25 / motion.frame_time;  // frames
  const int reach = static_cast<int>(std::ceil(3.0 * sigma));
  for (int round = 0; round < 3; ++round) {
    std::vector<double> sample(num_frames, std::numeric_limits<double>::quiet_NaN());
    for (int f = 0; f < num_frames; ++f) {
      for (const FootSample& foot : feet[f]) {
        if (!foot.slow) continue;
        const double sole = round == 0 ? foot.toe : std::min(foot.toe, foot.ankle - ankle_height);
        if (round == 2 && sole - placement.floor_by_frame[f] > 0.01 * height) continue;
        if (std::isnan(sample[f]) || sole < sample[f]) sample[f] = sole;
      }
    }
    std::vector<double> floor(num_frames, std::numeric_limits<double>::quiet_NaN());
    for (int f = 0; f < num_frames; ++f) {
      double sum = 0.0, weight = 0.0;
      for (int g = std::max(0, f - reach); g <= std::min(num_frames - 1, f + reach); ++g) {
        if (std::isnan(sample[g])) continue;
        const double w = std::exp(-0.5 * (g - f) * (g - f) / (sigma * sigma));
        sum += w * sample[g];
        weight += w;
      }
      if (weight > 1e-3) floor[f] = sum / weight;
    }
    int last = -1;
    for (int f = 0; f < num_frames; ++f) {
      if (!std::isnan(floor[f]))
        last = f;
      else if (last >= 0)
        floor[f] = floor[last];
    }
    last = -1;
    for (int f = num_frames - 1; f >= 0; --f) {
      if (!std::isnan(floor[f]))
        last = f;
      else if (last >= 0)
        floor[f] = floor[last];
    }
    if (last >= 0) placement.floor_by_frame = floor;
    ankle_height = estimate_ankle_height();
  }
  const double foot_reach = Average(length(E + B(Bone::kLeftFoot), B(Bone::kLeftFoot)),
                                    length(E + B(Bone::kRightFoot), B(Bone::kRightFoot)));
  raw.ankle_height = std::clamp(ankle_height, min_length, 0.8 * foot_reach);
  raw.foot_length =
      at_least(std::sqrt(foot_reach * foot_reach - raw.ankle_height * raw.ankle_height));
  const BodyShape defaults;
  raw.heel_length = at_least(raw.foot_length * defaults.heel_length / defaults.foot_length);
  raw.hip_half_width =
      at_least(0.5 * std::abs(q[B(Bone::kLeftThigh)].x() - q[B(Bone::kRightThigh)].x()));
  const double hips_y = Average(q[B(Bone::kLeftThigh)].y(), q[B(Bone::kRightThigh)].y());
  raw.hip_drop = at_least(q[B(Bone::kPelvis)].y() - hips_y);
  raw.pelvis_length = at_least(q[B(Bone::kAbdomen)].y() - (hips_y + raw.hip_drop));
  raw.abdomen_length = at_least(q[B(Bone::kChest)].y() - q[B(Bone::kAbdomen)].y());
  raw.chest_length = at_least(q[B(Bone::kHead)].y() - q[B(Bone::kChest)].y());
  raw.head_length = at_least(top - q[B(Bone::kHead)].y());
  raw.shoulder_half_width =
      at_least(0.5 * std::abs(q[B(Bone::kLeftUpperArm)].x() - q[B(Bone::kRightUpperArm)].x()));
  raw.shoulder_height =
      at_least(Average(q[B(Bone::kLeftUpperArm)].y(), q[B(Bone::kRightUpperArm)].y()) -
               q[B(Bone::kChest)].y());
  raw.upper_arm_length = at_least(Average(length(B(Bone::kLeftUpperArm), B(Bone::kLeftForearm)),
                                          length(B(Bone::kRightUpperArm), B(Bone::kRightForearm))));
  raw.forearm_length = at_least(Average(length(B(Bone::kLeftForearm), B(Bone::kLeftHand)),
                                        length(B(Bone::kRightForearm), B(Bone::kRightHand))));
  raw.hand_length = at_least(Average(length(B(Bone::kLeftHand), E + B(Bone::kLeftHand)),
                                     length(B(Bone::kRightHand), E + B(Bone::kRightHand))));

  placement.shape = options.shape ? *options.shape : raw.ScaledToHeight(options.performer_height_m);
  if (!placement.shape.IsValid(&why)) throw InputError("BVH import: " + why);
  placement.scale = placement.shape.Height() / raw.Height();

  return placement;
}

}  // namespace internal

bool BvhImportOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = "BVH import options: " + message;
    return false;
  };
  if (!(performer_height_m > 0.3 && performer_height_m < 3.0))
    return fail("performer_height_m must be in (0.3, 3) m");
  if (shape) {
    std::string shape_why;
    if (!shape->IsValid(&shape_why)) return fail(shape_why);
  }
  if (!(smoothness >= 0.0) || !std::isfinite(smoothness)) return fail("smoothness must be >= 0");
  return true;
}

BodyShape BvhBodyShape(const BvhMotion& motion, const BvhMapping& mapping, double height_m) {
  BvhImportOptions options;
  options.performer_height_m = height_m;
  return ComputePlacement(motion, mapping, options).shape;
}

std::vector<MappedFrame> MapBvhToTemplateWorld(const BvhMotion& motion, const BvhMapping& mapping,
                                               const BvhImportOptions& options) {
  const Placement placement = ComputePlacement(motion, mapping, options);
  std::vector<MappedFrame> frames(motion.NumFrames());
  for (int f = 0; f < motion.NumFrames(); ++f) {
    const std::vector<Eigen::Vector3d> points = BvhJointPositions(motion, f);
    for (int p = 0; p < 2 * kNumBones; ++p) {
      frames[f][p] = placement.point_index[p] >= 0
                         ? placement.Place(points[placement.point_index[p]], f)
                         : Eigen::Vector3d::Zero();
    }
  }
  return frames;
}

}  // namespace scanimate::sim
