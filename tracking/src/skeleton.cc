#include "scanimate/tracking/skeleton.h"

#include <algorithm>
#include <cassert>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "scanimate/core/error.h"

namespace scanimate::tracking {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Deg(double degrees) { return degrees * std::numbers::pi / 180.0; }

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX();
const Eigen::Vector3d kY = Eigen::Vector3d::UnitY();
const Eigen::Vector3d kZ = Eigen::Vector3d::UnitZ();

constexpr std::array<std::string_view, kNumBones> kBoneNames = {
    "pelvis",    "abdomen",         "chest",         "head",       "left_upper_arm", "left_forearm",
    "left_hand", "right_upper_arm", "right_forearm", "right_hand", "left_thigh",     "left_shank",
    "left_foot", "right_thigh",     "right_shank",   "right_foot",
};
constexpr std::array<std::string_view, kNumBones> kJointNames = {
    "root",       "spine",          "chest",       "neck",        "left_shoulder", "left_elbow",
    "left_wrist", "right_shoulder", "right_elbow", "right_wrist", "left_hip",      "left_knee",
    "left_ankle", "right_hip",      "right_knee",  "right_ankle",
};

DofInfo Rotation(std::string_view name, Bone bone, const Eigen::Vector3d& axis, double lower_deg,
                 double upper_deg) {
  return {name, static_cast<int>(bone), DofKind::kRotation, axis, Deg(lower_deg), Deg(upper_deg)};
}

// Axes are signed so that, on both sides, positive angles mean the same
// anatomical motion (flexion forward, abduction outward or upward).
std::array<DofInfo, kNumDofs> MakeDofs() {
  const int pelvis = static_cast<int>(Bone::kPelvis);
  return {{
      {"root_tx", pelvis, DofKind::kTranslation, kX, -kInf, kInf},
      {"root_ty", pelvis, DofKind::kTranslation, kY, -kInf, kInf},
      {"root_tz", pelvis, DofKind::kTranslation, kZ, -kInf, kInf},
      {"root_yaw", pelvis, DofKind::kRotation, kY, -kInf, kInf},
      {"root_pitch", pelvis, DofKind::kRotation, kX, -kInf, kInf},
      {"root_roll", pelvis, DofKind::kRotation, kZ, -kInf, kInf},
      Rotation("spine_flexion", Bone::kAbdomen, kX, -30, 60),
      Rotation("spine_lateral", Bone::kAbdomen, kZ, -35, 35),
      Rotation("spine_twist", Bone::kAbdomen, kY, -40, 40),
      Rotation("chest_flexion", Bone::kChest, kX, -20, 40),
      Rotation("chest_lateral", Bone::kChest, kZ, -25, 25),
      Rotation("chest_twist", Bone::kChest, kY, -35, 35),
      Rotation("neck_flexion", Bone::kHead, kX, -50, 60),
      Rotation("neck_lateral", Bone::kHead, kZ, -45, 45),
      Rotation("neck_twist", Bone::kHead, kY, -70, 70),
      Rotation("left_shoulder_abduction", Bone::kLeftUpperArm, kZ, -100, 120),
      Rotation("left_shoulder_flexion", Bone::kLeftUpperArm, -kY, -60, 130),
      Rotation("left_shoulder_twist", Bone::kLeftUpperArm, kX, -90, 90),
      Rotation("left_elbow_flexion", Bone::kLeftForearm, -kY, 0, 150),
      Rotation("left_wrist_flexion", Bone::kLeftHand, -kZ, -70, 80),
      Rotation("left_wrist_deviation", Bone::kLeftHand, -kY, -30, 30),
      Rotation("right_shoulder_abduction", Bone::kRightUpperArm, -kZ, -100, 120),
      Rotation("right_shoulder_flexion", Bone::kRightUpperArm, kY, -60, 130),
      Rotation("right_shoulder_twist", Bone::kRightUpperArm, -kX, -90, 90),
      Rotation("right_elbow_flexion", Bone::kRightForearm, kY, 0, 150),
      Rotation("right_wrist_flexion", Bone::kRightHand, kZ, -70, 80),
      Rotation("right_wrist_deviation", Bone::kRightHand, kY, -30, 30),
      Rotation("left_hip_flexion", Bone::kLeftThigh, -kX, -30, 120),
      Rotation("left_hip_abduction", Bone::kLeftThigh, kZ, -30, 60),
      Rotation("left_hip_twist", Bone::kLeftThigh, kY, -45, 45),
      Rotation("left_knee_flexion", Bone::kLeftShank, kX, 0, 150),
      Rotation("left_ankle_flexion", Bone::kLeftFoot, -kX, -50, 30),
      Rotation("left_ankle_inversion", Bone::kLeftFoot, kZ, -25, 25),
      Rotation("right_hip_flexion", Bone::kRightThigh, -kX, -30, 120),
      Rotation("right_hip_abduction", Bone::kRightThigh, -kZ, -30, 60),
      Rotation("right_hip_twist", Bone::kRightThigh, -kY, -45, 45),
      Rotation("right_knee_flexion", Bone::kRightShank, kX, 0, 150),
      Rotation("right_ankle_flexion", Bone::kRightFoot, -kX, -50, 30),
      Rotation("right_ankle_inversion", Bone::kRightFoot, -kZ, -25, 25),
  }};
}

struct DofTable {
  std::array<DofInfo, kNumDofs> dofs = MakeDofs();
  std::array<int, kNumBones> first{};
  std::array<int, kNumBones> count{};

  DofTable() {
    first.fill(-1);
    for (int d = 0; d < kNumDofs; ++d) {
      const int bone = dofs[d].bone;
      if (first[bone] < 0) first[bone] = d;
      if (first[bone] + count[bone] != d)
        throw std::logic_error("skeleton: dofs of a bone not contiguous");
      ++count[bone];
    }
    for (int bone = 0; bone < kNumBones; ++bone) {
      if (count[bone] == 0) throw std::logic_error("skeleton: bone without a degree of freedom");
    }
  }
};

const DofTable& Table() {
  static const DofTable table;
  return table;
}

}  // namespace

std::string_view BoneName(int bone) { return kBoneNames.at(bone); }
std::string_view JointName(int bone) { return kJointNames.at(bone); }

int BoneFromName(std::string_view name) {
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (kBoneNames[bone] == name || kJointNames[bone] == name) return bone;
  }
  return -1;
}

const std::array<DofInfo, kNumDofs>& Dofs() { return Table().dofs; }
int FirstDof(int bone) { return Table().first.at(bone); }
int NumDofs(int bone) { return Table().count.at(bone); }

PoseVector TPose() { return PoseVector::Zero(); }

PoseVector APose(double arm_down_deg) {
  PoseVector pose = TPose();
  pose[FirstDof(static_cast<int>(Bone::kLeftUpperArm))] = -Deg(arm_down_deg);
  pose[FirstDof(static_cast<int>(Bone::kRightUpperArm))] = -Deg(arm_down_deg);
  return pose;
}

PoseVector ClampToLimits(const PoseVector& pose) {
  PoseVector clamped = pose;
  const auto& dofs = Dofs();
  for (int d = 0; d < kNumDofs; ++d) clamped[d] = std::clamp(pose[d], dofs[d].lower, dofs[d].upper);
  return clamped;
}

double BodyShape::PelvisHeight() const {
  return ankle_height + shank_length + thigh_length + hip_drop;
}

double BodyShape::Height() const {
  return PelvisHeight() + pelvis_length + abdomen_length + chest_length + head_length;
}

BodyShape BodyShape::ScaledToHeight(double height) const {
  const double s = height / Height();
  BodyShape scaled = *this;
  for (double* length :
       {&scaled.hip_half_width, &scaled.hip_drop, &scaled.pelvis_length, &scaled.abdomen_length,
        &scaled.chest_length, &scaled.head_length, &scaled.shoulder_half_width,
        &scaled.shoulder_height, &scaled.upper_arm_length, &scaled.forearm_length,
        &scaled.hand_length, &scaled.thigh_length, &scaled.shank_length, &scaled.ankle_height,
        &scaled.foot_length, &scaled.heel_length}) {
    *length *= s;
  }
  return scaled;
}

bool BodyShape::IsValid(std::string* why) const {
  const std::pair<const char*, double> lengths[] = {
      {"hip_half_width", hip_half_width},
      {"hip_drop", hip_drop},
      {"pelvis_length", pelvis_length},
      {"abdomen_length", abdomen_length},
      {"chest_length", chest_length},
      {"head_length", head_length},
      {"shoulder_half_width", shoulder_half_width},
      {"shoulder_height", shoulder_height},
      {"upper_arm_length", upper_arm_length},
      {"forearm_length", forearm_length},
      {"hand_length", hand_length},
      {"thigh_length", thigh_length},
      {"shank_length", shank_length},
      {"ankle_height", ankle_height},
      {"foot_length", foot_length},
      {"heel_length", heel_length},
  };
  for (const auto& [name, value] : lengths) {
    if (!(value > 0.0) || !(value < 3.0)) {
      if (why)
        *why = std::string("body shape: ") + name + " must be in (0, 3) m, got " +
               std::to_string(value);
      return false;
    }
  }
  return true;
}

BoneOffsets ComputeBoneOffsets(const BodyShape& s) {
  BoneOffsets o;
  auto at = [&o](Bone bone) -> Eigen::Vector3d& { return o[static_cast<int>(bone)]; };
  at(Bone::kPelvis) = {0, s.PelvisHeight(), 0};
  at(Bone::kAbdomen) = {0, s.pelvis_length, 0};
  at(Bone::kChest) = {0, s.abdomen_length, 0};
  at(Bone::kHead) = {0, s.chest_length, 0};
  for (double side : {1.0, -1.0}) {
    const bool left = side > 0;
    at(left ? Bone::kLeftUpperArm : Bone::kRightUpperArm) = {side * s.shoulder_half_width,
                                                             s.shoulder_height, 0};
    at(left ? Bone::kLeftForearm : Bone::kRightForearm) = {side * s.upper_arm_length, 0, 0};
    at(left ? Bone::kLeftHand : Bone::kRightHand) = {side * s.forearm_length, 0, 0};
    at(left ? Bone::kLeftThigh : Bone::kRightThigh) = {side * s.hip_half_width, -s.hip_drop, 0};
    at(left ? Bone::kLeftShank : Bone::kRightShank) = {0, -s.thigh_length, 0};
    at(left ? Bone::kLeftFoot : Bone::kRightFoot) = {0, -s.shank_length, 0};
  }
  return o;
}

BoneOffsets ComputeEndOffsets(const BodyShape& s) {
  BoneOffsets o;
  for (auto& v : o) v.setZero();
  o[static_cast<int>(Bone::kHead)] = {0, s.head_length, 0};
  o[static_cast<int>(Bone::kLeftHand)] = {s.hand_length, 0, 0};
  o[static_cast<int>(Bone::kRightHand)] = {-s.hand_length, 0, 0};
  o[static_cast<int>(Bone::kLeftFoot)] = {0, -s.ankle_height, s.foot_length};
  o[static_cast<int>(Bone::kRightFoot)] = {0, -s.ankle_height, s.foot_length};
  return o;
}

Skeleton::Skeleton(const BodyShape& shape) : shape_(shape) {
  std::string why;
  if (!shape.IsValid(&why)) throw InputError(why);
  offsets_ = ComputeBoneOffsets(shape);
  end_offsets_ = ComputeEndOffsets(shape);
}

std::array<RigidTransform<double>, kNumBones> Skeleton::WorldFromBone(
    const PoseVector& pose) const {
  std::array<RigidTransform<double>, kNumBones> world_from_bone;
  ComputeWorldFromBone<double>(offsets_, pose.data(), &world_from_bone);
  return world_from_bone;
}

std::array<Eigen::Vector3d, kNumBones> Skeleton::JointPositions(const PoseVector& pose) const {
  const auto world_from_bone = WorldFromBone(pose);
  std::array<Eigen::Vector3d, kNumBones> joints;
  for (int bone = 0; bone < kNumBones; ++bone) joints[bone] = world_from_bone[bone].translation;
  return joints;
}

std::array<Eigen::Vector3d, kNumBones> Skeleton::EndPositions(const PoseVector& pose) const {
  const auto world_from_bone = WorldFromBone(pose);
  std::array<Eigen::Vector3d, kNumBones> ends;
  for (int bone = 0; bone < kNumBones; ++bone)
    ends[bone] = world_from_bone[bone] * end_offsets_[bone];
  return ends;
}

std::array<Eigen::Vector3d, 2> FootSolePoints(
    const Skeleton& skeleton, const std::array<RigidTransform<double>, kNumBones>& world_from_bone,
    int foot) {
  assert(foot == static_cast<int>(Bone::kLeftFoot) || foot == static_cast<int>(Bone::kRightFoot));
  const BodyShape& shape = skeleton.shape();
  const Eigen::Vector3d heel(0.0, -shape.ankle_height, -shape.heel_length);
  return {world_from_bone[foot] * heel, world_from_bone[foot] * skeleton.end_offsets()[foot]};
}

}  // namespace scanimate::tracking
