#pragma once
// The template body's kinematic skeleton (Carranza et al. 2003; DESIGN.md
// "The template body"): 16 bones, one joint at the near end of each, 39
// degrees of freedom.
//
// Frames. World: metres, y up, floor y = 0, the body faces +z, so its left
// is +x. Every bone frame has its origin at the bone's joint and, in the zero
// pose, the orientation of the world. The zero pose is a T-pose: arms
// straight along +x (left) and -x (right), palms down, legs straight down,
// feet pointing along +z.
//
// Pose. A pose is kNumDofs numbers: the root translation (displacement of
// the pelvis joint from where it stands in the zero pose, metres) and then, per joint, angles in
// radians about fixed axes of the parent frame, applied in the listed order:
//   bone_rotation = R(axis_1, a_1) * R(axis_2, a_2) * ...
// The axes are signed so that positive angles mean flexion for the hinges
// (elbow, knee): Dofs() lists every axis and its limits.
//
// Forward kinematics is a template on the scalar type so that Ceres can
// differentiate it with Jets (ceres::AutoDiffCostFunction), on the pose and,
// for shape fitting, on the bone offsets too.
#include <array>
#include <cmath>
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace scanimate::tracking {

enum class Bone : int {
  kPelvis = 0,
  kAbdomen,
  kChest,
  kHead,
  kLeftUpperArm,
  kLeftForearm,
  kLeftHand,
  kRightUpperArm,
  kRightForearm,
  kRightHand,
  kLeftThigh,
  kLeftShank,
  kLeftFoot,
  kRightThigh,
  kRightShank,
  kRightFoot,
};
inline constexpr int kNumBones = 16;
inline constexpr int kRootBone = 0;

// Parent bone of each bone (-1 for the pelvis, the root). Parents come
// before their children, so a loop in bone order visits parents first.
inline constexpr std::array<int, kNumBones> kBoneParent = {
    -1, 0,  1,  2,  // pelvis, abdomen, chest, head
    2,  4,  5,      // left arm
    2,  7,  8,      // right arm
    0,  10, 11,     // left leg
    0,  13, 14,     // right leg
};

// "pelvis", "abdomen", ..., "left_upper_arm", ..., "right_foot": the segment
// labels of the template mesh and the names used in files.
std::string_view BoneName(int bone);
// Name of the joint at the near end of a bone: "root", "spine", "chest",
// "neck", "left_shoulder", "left_elbow", "left_wrist", ..., "left_hip",
// "left_knee", "left_ankle", ...
std::string_view JointName(int bone);
// Bone index of a bone or joint name; -1 when there is none.
int BoneFromName(std::string_view bone_or_joint_name);

inline constexpr int kNumDofs = 39;

enum class DofKind { kTranslation, kRotation };

struct DofInfo {
  std::string_view name;  // e.g. "root_tx", "left_elbow_flexion"
  int bone;               // the bone this degree of freedom moves
  DofKind kind;
  Eigen::Vector3d axis;  // unit axis, in the parent bone's frame
  double lower;          // limits (metres or radians); +-infinity at the root
  double upper;
};

// Every degree of freedom, in pose-vector order; the ones of a bone are
// contiguous, from FirstDof(bone) for NumDofs(bone) entries.
const std::array<DofInfo, kNumDofs>& Dofs();
int FirstDof(int bone);
int NumDofs(int bone);

using PoseVector = Eigen::Matrix<double, kNumDofs, 1>;

// The zero pose: the T-pose, standing on the floor at the origin.
PoseVector TPose();
// Arms lowered by `arm_down_deg` from the T-pose (A-pose: about 45).
PoseVector APose(double arm_down_deg = 45.0);
// Clamps every angle into its limits.
PoseVector ClampToLimits(const PoseVector& pose);

// Shape parameters fitted to a performer once (metres).
struct BodyShape {
  double hip_half_width = 0.09;       // pelvis joint to hip joint, along x
  double hip_drop = 0.06;             // pelvis joint down to hip joint
  double pelvis_length = 0.10;        // pelvis joint up to spine joint
  double abdomen_length = 0.20;       // spine joint up to chest joint
  double chest_length = 0.23;         // chest joint up to neck joint
  double head_length = 0.24;          // neck joint up to top of head
  double shoulder_half_width = 0.18;  // chest axis to shoulder joint, along x
  double shoulder_height = 0.18;      // chest joint up to shoulder joint
  double upper_arm_length = 0.29;
  double forearm_length = 0.26;
  double hand_length = 0.19;
  double thigh_length = 0.43;
  double shank_length = 0.42;
  double ankle_height = 0.07;  // ankle joint above the floor
  double foot_length = 0.20;   // ankle joint forward to toe tip, along +z
  double heel_length = 0.06;   // ankle joint back to heel, along -z

  // Floor to pelvis joint in the zero pose: the leg chain plus the hip drop.
  double PelvisHeight() const;
  // Standing height, floor to top of head, in the zero pose.
  double Height() const;
  // The same proportions scaled to another standing height.
  BodyShape ScaledToHeight(double height) const;
  bool IsValid(std::string* why) const;
};

// Position of each bone's joint in its parent's frame, in the zero pose
// (the pelvis: its world position in the zero pose).
using BoneOffsets = std::array<Eigen::Vector3d, kNumBones>;
BoneOffsets ComputeBoneOffsets(const BodyShape& shape);

// Far ends of the bones that have no child, in their bone's frame: the top
// of the head, the tips of the hands and the toes. Zero for other bones.
BoneOffsets ComputeEndOffsets(const BodyShape& shape);

template <typename T>
struct RigidTransform {
  Eigen::Matrix<T, 3, 3> rotation = Eigen::Matrix<T, 3, 3>::Identity();
  Eigen::Matrix<T, 3, 1> translation = Eigen::Matrix<T, 3, 1>::Zero();

  Eigen::Matrix<T, 3, 1> operator*(const Eigen::Matrix<T, 3, 1>& x) const {
    return rotation * x + translation;
  }
};

// Rotation by `angle` about a unit axis (Rodrigues).
template <typename T>
Eigen::Matrix<T, 3, 3> AxisAngleRotation(const Eigen::Vector3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  const T c = cos(angle);
  const T s = sin(angle);
  const T one_minus_c = T(1.0) - c;
  Eigen::Matrix<T, 3, 3> R;
  const T x = T(axis.x()), y = T(axis.y()), z = T(axis.z());
  R(0, 0) = c + x * x * one_minus_c;
  R(0, 1) = x * y * one_minus_c - z * s;
  R(0, 2) = x * z * one_minus_c + y * s;
  R(1, 0) = y * x * one_minus_c + z * s;
  R(1, 1) = c + y * y * one_minus_c;
  R(1, 2) = y * z * one_minus_c - x * s;
  R(2, 0) = z * x * one_minus_c - y * s;
  R(2, 1) = z * y * one_minus_c + x * s;
  R(2, 2) = c + z * z * one_minus_c;
  return R;
}

// Forward kinematics. `pose`: kNumDofs values. `offsets`: each bone's joint
// in its parent's frame (BoneOffsets, possibly as Jets). Fills
// world_from_bone for every bone.
template <typename T>
void ComputeWorldFromBone(const std::array<Eigen::Matrix<T, 3, 1>, kNumBones>& offsets,
                          const T* pose,
                          std::array<RigidTransform<T>, kNumBones>* world_from_bone) {
  const auto& dofs = Dofs();
  for (int bone = 0; bone < kNumBones; ++bone) {
    RigidTransform<T> parent_from_bone;
    parent_from_bone.translation = offsets[bone];
    const int first = FirstDof(bone);
    for (int d = first; d < first + NumDofs(bone); ++d) {
      if (dofs[d].kind == DofKind::kTranslation) {
        parent_from_bone.translation += dofs[d].axis.cast<T>() * pose[d];
      } else {
        parent_from_bone.rotation =
            parent_from_bone.rotation * AxisAngleRotation(dofs[d].axis, pose[d]);
      }
    }
    const int parent = kBoneParent[bone];
    if (parent < 0) {
      (*world_from_bone)[bone] = parent_from_bone;
    } else {
      const RigidTransform<T>& world_from_parent = (*world_from_bone)[parent];
      (*world_from_bone)[bone].rotation = world_from_parent.rotation * parent_from_bone.rotation;
      (*world_from_bone)[bone].translation = world_from_parent * parent_from_bone.translation;
    }
  }
}

// The double-precision skeleton of one performer: shape plus the derived
// offsets, with convenience forward kinematics.
class Skeleton {
 public:
  explicit Skeleton(const BodyShape& shape = BodyShape());

  const BodyShape& shape() const { return shape_; }
  const BoneOffsets& offsets() const { return offsets_; }
  const BoneOffsets& end_offsets() const { return end_offsets_; }

  std::array<RigidTransform<double>, kNumBones> WorldFromBone(const PoseVector& pose) const;
  // World position of every joint (the bone frames' origins).
  std::array<Eigen::Vector3d, kNumBones> JointPositions(const PoseVector& pose) const;
  // World position of the end of every leaf bone (head top, hand tips, toes).
  std::array<Eigen::Vector3d, kNumBones> EndPositions(const PoseVector& pose) const;

 private:
  BodyShape shape_;
  BoneOffsets offsets_;
  BoneOffsets end_offsets_;
};

// The two points of a foot's sole, world positions: heel (below the ankle,
// heel_length back) and toe tip. `foot` is Bone::kLeftFoot or kRightFoot.
std::array<Eigen::Vector3d, 2> FootSolePoints(
    const Skeleton& skeleton, const std::array<RigidTransform<double>, kNumBones>& world_from_bone,
    int foot);

}  // namespace scanimate::tracking
