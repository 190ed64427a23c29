#pragma once
// The template as an articulated body rebuilt from its labelled reference
// mesh alone (template_reference.obj and template_labels.json, whatever
// shape and rest pose they were written in): each segment rigid, joined to
// its parent (tracking::kBoneParent) by a ball joint where the two segments
// overlap, and scaled along with its children. What the correspondence tool
// poses to fit a scan (suggest.h) and to preview a retarget (preview.h).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "scanimate/core/mesh.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::correspond {

using tracking::kBoneParent;
using tracking::kNumBones;

// A pose as one flat parameter vector (what Ceres differentiates):
//   [0, 3)       the pelvis joint's world position
//   [3]          log of the global scale
//   [4 + 3b, +3) bone b's rotation relative to its parent (angle-axis, in
//                the reference mesh's axes; the pelvis's is the global one)
//   [52 + b]     log of bone b's own scale (its segment and its children's
//                joints, on top of the global scale)
// All zero but the pelvis position (= joints()[0]) is the reference pose.
inline constexpr int kPoseParams = 3 + 1 + 3 * kNumBones + kNumBones;
inline constexpr int kRotationParam = 4;
inline constexpr int kBoneScaleParam = 4 + 3 * kNumBones;
using ArticulatedPose = Eigen::Matrix<double, kPoseParams, 1>;

class ArticulatedTemplate {
 public:
  // labels: per triangle of `reference`, its bone (tracking's numbering, as
  // ReadTemplateLabels gives). Throws InputError naming `source` when the
  // label count differs from the triangles or a bone has no triangle.
  ArticulatedTemplate(const Mesh& reference, const std::vector<int>& labels,
                      const std::string& source);

  const Mesh& reference() const { return reference_; }
  const std::vector<int>& triangle_bone() const { return triangle_bone_; }
  const std::vector<int>& vertex_bone() const { return vertex_bone_; }
  // Each bone's joint in reference coordinates (the pelvis's: its centre).
  const std::array<Eigen::Vector3d, kNumBones>& joints() const { return joints_; }
  // The reference pose (posing it gives the reference mesh back).
  ArticulatedPose ReferencePose() const;

  // The posed reference vertices (#V by 3, same order).
  Vertices Pose(const ArticulatedPose& pose) const;

  // World transforms of every bone: position = scale * rotation * (x -
  // joint) + origin, for x in reference coordinates.
  template <typename T>
  struct BoneTransform {
    Eigen::Matrix<T, 3, 3> rotation;
    Eigen::Matrix<T, 3, 1> origin;
    T scale;
  };
  template <typename T>
  std::array<BoneTransform<T>, kNumBones> Transforms(const T* pose) const;
  // One bone's, through its chain of parents only (for costs on one bone).
  template <typename T>
  BoneTransform<T> TransformOf(const T* pose, int bone) const;
  // One reference point of `bone` posed.
  template <typename T>
  Eigen::Matrix<T, 3, 1> PosePoint(const BoneTransform<T>& transform, int bone,
                                   const Eigen::Vector3d& reference_point) const {
    return transform.scale *
               (transform.rotation * (reference_point - joints_[bone]).template cast<T>()) +
           transform.origin;
  }

 private:
  // Bone `bone`'s transform from its parent's (ignored for the pelvis).
  template <typename T>
  BoneTransform<T> Child(const BoneTransform<T>& parent, const T* pose, int bone) const;

  Mesh reference_;
  std::vector<int> triangle_bone_;
  std::vector<int> vertex_bone_;
  std::array<Eigen::Vector3d, kNumBones> joints_;
};

// Angle-axis to rotation matrix, differentiable at zero (Ceres's
// AngleAxisToRotationMatrix, column-major).
template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromAngleAxis(const T* angle_axis);

}  // namespace scanimate::correspond

#include <ceres/rotation.h>

namespace scanimate::correspond {

template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromAngleAxis(const T* angle_axis) {
  Eigen::Matrix<T, 3, 3> r;
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::ColumnMajorAdapter3x3(r.data()));
  return r;
}

template <typename T>
ArticulatedTemplate::BoneTransform<T> ArticulatedTemplate::Child(const BoneTransform<T>& parent,
                                                                 const T* pose, int bone) const {
  using std::exp;
  const Eigen::Matrix<T, 3, 3> local = RotationFromAngleAxis(pose + kRotationParam + 3 * bone);
  const T scale = exp(pose[3] + pose[kBoneScaleParam + bone]);
  if (kBoneParent[bone] < 0)
    return {local, Eigen::Matrix<T, 3, 1>(pose[0], pose[1], pose[2]), scale};
  // The joint moves with the parent segment.
  return {parent.rotation * local, PosePoint(parent, kBoneParent[bone], joints_[bone]), scale};
}

template <typename T>
std::array<ArticulatedTemplate::BoneTransform<T>, kNumBones> ArticulatedTemplate::Transforms(
    const T* pose) const {
  std::array<BoneTransform<T>, kNumBones> out;
  for (int b = 0; b < kNumBones; ++b)  // parents come first
    out[b] = Child(kBoneParent[b] < 0 ? out[b] : out[kBoneParent[b]], pose, b);
  return out;
}

template <typename T>
ArticulatedTemplate::BoneTransform<T> ArticulatedTemplate::TransformOf(const T* pose,
                                                                       int bone) const {
  std::array<int, kNumBones> chain;
  int length = 0;
  for (int b = bone; b >= 0; b = kBoneParent[b]) chain[length++] = b;
  BoneTransform<T> transform;
  for (int k = length - 1; k >= 0; --k) transform = Child(transform, pose, chain[k]);
  return transform;
}

}  // namespace scanimate::correspond
