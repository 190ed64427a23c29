#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "pose_fit.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
using tracking::BodyShape;
using tracking::Bone;
using tracking::BoneFromName;
using tracking::BoneName;
using tracking::BvhJointPositions;
using tracking::BvhMotion;
using tracking::BvhRestPositions;
using tracking::BvhStandingHeight;
using tracking::BvhUpAxis;
using tracking::DofKind;
using tracking::Dofs;
using tracking::FirstDof;
using tracking::JointName;
using tracking::kBoneParent;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::NumDofs;
using tracking::PoseVector;
using tracking::RigidTransform;
using tracking::Skeleton;
using tracking::TPose;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr int kLeafBones[] = {static_cast<int>(Bone::kHead), static_cast<int>(Bone::kLeftHand),
                              static_cast<int>(Bone::kRightHand), static_cast<int>(Bone::kLeftFoot),
                              static_cast<int>(Bone::kRightFoot)};

bool IsLeaf(int bone) {
  return std::find(std::begin(kLeafBones), std::end(kLeafBones), bone) != std::end(kLeafBones);
}

int B(Bone bone) { return static_cast<int>(bone); }

// ---------------------------------------------------------------- names

// Lower case, without a namespace prefix ("mixamorig:") and separators.
std::string Normalize(std::string_view name) {
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  std::string out;
  for (char c : name) {
    if (c == ' ' || c == '_' || c == '.' || c == '-') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

enum class Side { kNone, kLeft, kRight };

const std::set<std::string>& LimbBases() {
  static const std::set<std::string> bases = {
      "upleg",     "upperleg",   "thigh",    "hip",     "femur",    "leg",     "lowerleg",
      "knee",      "shin",       "calf",     "tibia",   "foot",     "ankle",   "toebase",
      "toe",       "toes",       "ball",     "arm",     "upperarm", "shldr",   "shoulder",
      "humerus",   "forearm",    "lowerarm", "elbow",   "radius",   "hand",    "wrist",
      "collar",    "clavicle",   "hipjoint", "buttock", "thumb",    "fingers", "fingerbase",
      "handindex", "handindex1", "toeend",   "footend"};
  return bases;
}

// Side and the name's base ("LeftUpLeg" -> left, "upleg"; "lShin" -> left,
// "shin"; "hand_R" -> right, "hand").
std::pair<Side, std::string> SplitSide(std::string_view original) {
  std::string_view name = original;
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  const std::string n = Normalize(name);
  auto starts = [&](std::string_view p) {
    return n.size() > p.size() && n.compare(0, p.size(), p) == 0;
  };
  auto ends = [&](std::string_view p) {
    return n.size() > p.size() && n.compare(n.size() - p.size(), p.size(), p) == 0;
  };
  if (starts("left")) return {Side::kLeft, n.substr(4)};
  if (starts("right")) return {Side::kRight, n.substr(5)};
  if (ends("left")) return {Side::kLeft, n.substr(0, n.size() - 4)};
  if (ends("right")) return {Side::kRight, n.substr(0, n.size() - 5)};
  if (n.size() > 1 && (n[0] == 'l' || n[0] == 'r') && LimbBases().count(n.substr(1)))
    return {n[0] == 'l' ? Side::kLeft : Side::kRight, n.substr(1)};
  // A trailing side letter after a separator: "hand_L", "hand.r".
  if (name.size() > 2) {
    const char last = static_cast<char>(std::tolower(static_cast<unsigned char>(name.back())));
    const char before = name[name.size() - 2];
    if ((last == 'l' || last == 'r') &&
        (before == '_' || before == '.' || before == ' ' || before == '-'))
      return {last == 'l' ? Side::kLeft : Side::kRight, n.substr(0, n.size() - 1)};
  }
  return {Side::kNone, n};
}

bool IsDescendant(const BvhMotion& motion, int joint, int ancestor) {
  for (int j = joint; j >= 0; j = motion.joints[j].parent) {
    if (j == ancestor) return true;
  }
  return false;
}

// The first joint of `side` whose base is the earliest of `bases` (below
// `below` when that is >= 0).
int FindLimbJoint(const BvhMotion& motion, Side side, std::initializer_list<std::string_view> bases,
                  int below) {
  for (std::string_view base : bases) {
    for (std::size_t j = 0; j < motion.joints.size(); ++j) {
      const auto [s, b] = SplitSide(motion.joints[j].name);
      if (s == side && b == base && (below < 0 || IsDescendant(motion, static_cast<int>(j), below)))
        return static_cast<int>(j);
    }
  }
  return -1;
}

// The End Site below `joint` farthest from it in the rest pose (the joint's
// own one counts); -1 when there is none.
int FarthestEndSite(const BvhMotion& motion, const std::vector<Eigen::Vector3d>& rest, int joint) {
  int best = -1;
  double best_distance = -1.0;
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    if (!motion.joints[j].has_end_site || !IsDescendant(motion, static_cast<int>(j), joint))
      continue;
    const int point = motion.EndSiteIndex(static_cast<int>(j));
    const double distance = (rest[point] - rest[joint]).norm();
    if (distance > best_distance) {
      best_distance = distance;
      best = static_cast<int>(j);
    }
  }
  return best;
}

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

BvhPoint DefaultEnd(const BvhMotion& motion, const std::vector<Eigen::Vector3d>& rest, int joint) {
  if (motion.joints[joint].has_end_site) return {motion.joints[joint].name, true};
  const int end = FarthestEndSite(motion, rest, joint);
  if (end >= 0) return {motion.joints[end].name, true};
  return {};
}

// ---------------------------------------------------------------- placement

// How BVH points land in the template's world: rotated into its axes
// (file units, "aligned"), the frame's floor height subtracted, the
// start moved over the origin, scaled to metres.
struct Placement {
  BodyShape shape;
  double scale = 1.0;                                             // metres per file unit
  Eigen::Matrix3d world_from_file = Eigen::Matrix3d::Identity();  // rotation
  std::vector<double> floor_by_frame;                             // aligned floor height per frame
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // aligned hips' midpoint of frame 0
  std::array<int, 2 * kNumBones> point_index{};     // into BvhJointPositions; -1: none

  Eigen::Vector3d Place(const Eigen::Vector3d& file, int frame) const {
    Eigen::Vector3d aligned = world_from_file * file;
    aligned.y() -= floor_by_frame[frame];
    aligned.x() -= start.x();
    aligned.z() -= start.z();
    return scale * aligned;
  }
};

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

}  // namespace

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

// ---------------------------------------------------------------- mapping

BvhMapping DetectBvhMapping(const BvhMotion& motion) {
  BvhMapping mapping;
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  int head = -1;  // the BVH joint named *head*
  // The template's own names (a BVH written by TemplateMotionToBvh).
  bool all_template = true;
  for (int bone = 0; bone < kNumBones; ++bone)
    all_template = all_template && motion.FindJoint(JointName(bone)) >= 0;
  if (all_template) {
    for (int bone = 0; bone < kNumBones; ++bone) mapping.bvh_joint_for_bone[bone] = JointName(bone);
    mapping.source = "template joint names";
  } else {
    mapping.source = "names and spine chain";
    auto name = [&](int j) { return j >= 0 ? motion.joints[j].name : std::string(); };
    // Head and the spine chain from the root to it.
    for (std::size_t j = 0; j < motion.joints.size() && head < 0; ++j)
      if (Normalize(motion.joints[j].name) == "head") head = static_cast<int>(j);
    for (std::size_t j = 0; j < motion.joints.size() && head < 0; ++j) {
      const std::string n = Normalize(motion.joints[j].name);
      if (n.find("head") != std::string::npos && n.find("end") == std::string::npos &&
          n.find("top") == std::string::npos)
        head = static_cast<int>(j);
    }
    for (Side side : {Side::kLeft, Side::kRight}) {
      const bool left = side == Side::kLeft;
      const int hip =
          FindLimbJoint(motion, side, {"upleg", "upperleg", "thigh", "hip", "femur"}, -1);
      const int knee =
          FindLimbJoint(motion, side, {"leg", "lowerleg", "knee", "shin", "calf", "tibia"}, hip);
      const int ankle = FindLimbJoint(motion, side, {"foot", "ankle"}, knee);
      const int shoulder =
          FindLimbJoint(motion, side, {"arm", "upperarm", "shldr", "shoulder", "humerus"}, -1);
      const int elbow =
          FindLimbJoint(motion, side, {"forearm", "lowerarm", "elbow", "radius"}, shoulder);
      const int wrist = FindLimbJoint(motion, side, {"hand", "wrist"}, elbow);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftThigh : Bone::kRightThigh)] = name(hip);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftShank : Bone::kRightShank)] = name(knee);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftFoot : Bone::kRightFoot)] = name(ankle);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftUpperArm : Bone::kRightUpperArm)] =
          name(shoulder);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftForearm : Bone::kRightForearm)] = name(elbow);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftHand : Bone::kRightHand)] = name(wrist);
    }
    if (head >= 0) {
      std::vector<int> path;
      for (int j = head; j >= 0; j = motion.joints[j].parent) path.insert(path.begin(), j);
      mapping.bvh_joint_for_bone[B(Bone::kPelvis)] = name(path.front());
      // Chest: the deepest joint of the path above the left shoulder.
      const int shoulder = motion.FindJoint(mapping.bvh_joint_for_bone[B(Bone::kLeftUpperArm)]);
      int chest_at = -1;
      for (std::size_t k = 1; k + 1 < path.size(); ++k) {
        if (shoulder >= 0 && IsDescendant(motion, shoulder, path[k]) && shoulder != path[k])
          chest_at = static_cast<int>(k);
      }
      if (chest_at > 0) {
        mapping.bvh_joint_for_bone[B(Bone::kChest)] = name(path[chest_at]);
        for (int k = 1; k < chest_at; ++k) {
          if ((rest[path[k]] - rest[path[0]]).norm() > 1e-9) {
            mapping.bvh_joint_for_bone[B(Bone::kAbdomen)] = name(path[k]);
            break;
          }
        }
        // Neck: the head's parent when it is above the chest, else the head.
        const int neck_at = static_cast<int>(path.size()) - 2 > chest_at
                                ? static_cast<int>(path.size()) - 2
                                : static_cast<int>(path.size()) - 1;
        mapping.bvh_joint_for_bone[B(Bone::kHead)] = name(path[neck_at]);
      }
    }
  }
  std::vector<std::string> missing;
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (mapping.bvh_joint_for_bone[bone].empty()) missing.emplace_back(JointName(bone));
  }
  // Leaf ends: the joint's End Site, else the farthest one below it.
  for (int bone : kLeafBones) {
    const int joint = motion.FindJoint(mapping.bvh_joint_for_bone[bone]);
    if (joint < 0 || !mapping.bvh_end_for_bone[bone].joint.empty()) continue;
    if (bone == B(Bone::kHead) && !motion.joints[joint].has_end_site && head >= 0) {
      BvhPoint& end = mapping.bvh_end_for_bone[bone];
      if (head != joint && motion.joints[head].has_end_site) end = {motion.joints[head].name, true};
      // A child of the head named *top* or *end* (Mixamo's HeadTop_End).
      for (std::size_t j = 0; j < motion.joints.size() && end.joint.empty(); ++j) {
        const std::string n = Normalize(motion.joints[j].name);
        if (motion.joints[j].parent == head &&
            (n.find("top") != std::string::npos || n.find("end") != std::string::npos))
          end = {motion.joints[j].name, false};
      }
      // No End Site on the head (DAZ: the eyes hang below it): the head
      // joint itself marks the head's direction.
      if (end.joint.empty() && head != joint) end = {motion.joints[head].name, false};
      if (!end.joint.empty()) continue;
    }
    mapping.bvh_end_for_bone[bone] = DefaultEnd(motion, rest, joint);
    if (mapping.bvh_end_for_bone[bone].joint.empty())
      missing.push_back(std::string(BoneName(bone)) + " end");
  }
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    std::string names;
    for (const auto& joint : motion.joints) names += (names.empty() ? "" : " ") + joint.name;
    throw InputError("BVH mapping: cannot map the template joints " + list +
                     " onto the BVH joints (" + names + "); give a mapping file");
  }
  return mapping;
}

BvhMapping ReadBvhMapping(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open mapping file");
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path.string() + ": not valid JSON: " + error.what());
  }
  auto fail = [&](const std::string& what) { throw InputError(path.string() + ": " + what); };
  if (!root.is_object()) fail("expected a JSON object");
  for (const auto& [key, value] : root.items()) {
    if (key != "joints" && key != "ends") fail("unknown key '" + key + "' (expected joints, ends)");
  }
  if (!root.contains("joints") || !root["joints"].is_object()) fail("'joints' must be an object");
  BvhMapping mapping;
  mapping.source = path.string();
  for (const auto& [key, value] : root["joints"].items()) {
    const int bone = BoneFromName(key);
    if (bone < 0) fail("joints: unknown template joint '" + key + "'");
    if (!value.is_string() || value.get<std::string>().empty())
      fail("joints." + key + ": expected a BVH joint name");
    mapping.bvh_joint_for_bone[bone] = value.get<std::string>();
  }
  std::string missing;
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (mapping.bvh_joint_for_bone[bone].empty())
      missing += (missing.empty() ? "" : ", ") + std::string(JointName(bone));
  }
  if (!missing.empty()) fail("joints: missing template joints " + missing);
  if (root.contains("ends")) {
    if (!root["ends"].is_object()) fail("'ends' must be an object");
    for (const auto& [key, value] : root["ends"].items()) {
      const int bone = BoneFromName(key);
      if (bone < 0 || !IsLeaf(bone))
        fail("ends: '" + key +
             "' is not a leaf bone (head, left_hand, right_hand, left_foot, right_foot)");
      if (!value.is_string() || value.get<std::string>().empty())
        fail("ends." + key + ": expected a BVH joint name");
      std::string name = value.get<std::string>();
      BvhPoint point{name, false};
      const std::string suffix = "/End Site";
      if (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
        point = {name.substr(0, name.size() - suffix.size()), true};
      mapping.bvh_end_for_bone[bone] = point;
    }
  }
  return mapping;
}

// ---------------------------------------------------------------- import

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

// ---------------------------------------------------------------- resample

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
