#include "scanimate/tracking/skeleton.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"

#include <numbers>
#include <random>
#include <set>

namespace scanimate::tracking {
namespace {

Eigen::Vector3d Joint(const Skeleton& skeleton, const PoseVector& pose, Bone bone) {
  return skeleton.JointPositions(pose)[static_cast<int>(bone)];
}

TEST(SkeletonTest, LayoutHas39DofsAndNamesRoundTrip) {
  EXPECT_EQ(Dofs().size(), 39u);
  std::set<std::string_view> names;
  for (const DofInfo& dof : Dofs()) {
    EXPECT_TRUE(names.insert(dof.name).second) << dof.name;
    EXPECT_NEAR(dof.axis.norm(), 1.0, 1e-15) << dof.name;
    EXPECT_LE(dof.lower, dof.upper) << dof.name;
  }
  EXPECT_EQ(NumDofs(static_cast<int>(Bone::kPelvis)), 6);
  EXPECT_EQ(NumDofs(static_cast<int>(Bone::kLeftForearm)), 1);
  EXPECT_EQ(NumDofs(static_cast<int>(Bone::kRightFoot)), 2);
  for (int bone = 0; bone < kNumBones; ++bone) {
    EXPECT_EQ(BoneFromName(BoneName(bone)), bone);
    EXPECT_EQ(BoneFromName(JointName(bone)), bone);
    EXPECT_LT(kBoneParent[bone], bone);
  }
  EXPECT_EQ(BoneFromName("tail"), -1);
}

TEST(SkeletonTest, TPoseStandsOnTheFloorWithTheLeftArmAlongPlusX) {
  const Skeleton skeleton;
  const PoseVector pose = TPose();
  const auto ends = skeleton.EndPositions(pose);
  EXPECT_NEAR(ends[static_cast<int>(Bone::kHead)].y(), skeleton.shape().Height(), 1e-12);
  EXPECT_NEAR(ends[static_cast<int>(Bone::kLeftFoot)].y(), 0.0, 1e-12);
  EXPECT_GT(ends[static_cast<int>(Bone::kLeftFoot)].z(), 0.1);
  EXPECT_NEAR(skeleton.shape().Height(), 1.75, 1e-9);
  const Eigen::Vector3d left_hand = ends[static_cast<int>(Bone::kLeftHand)];
  const Eigen::Vector3d right_hand = ends[static_cast<int>(Bone::kRightHand)];
  EXPECT_GT(left_hand.x(), 0.8);
  EXPECT_NEAR(left_hand.x(), -right_hand.x(), 1e-12);
  EXPECT_NEAR(left_hand.y(), Joint(skeleton, pose, Bone::kLeftUpperArm).y(), 1e-12);
}

TEST(SkeletonTest, PositiveAnglesMeanTheSameMotionOnBothSides) {
  const Skeleton skeleton;
  const double angle = 0.5;
  auto moved = [&](const char* dof_name, Bone child) {
    PoseVector pose = TPose();
    for (int d = 0; d < kNumDofs; ++d) {
      if (Dofs()[d].name == dof_name) pose[d] = angle;
    }
    return Eigen::Vector3d(Joint(skeleton, pose, child) - Joint(skeleton, TPose(), child));
  };
  // Elbow flexion brings the hands forward, knee flexion the feet backward.
  EXPECT_GT(moved("left_elbow_flexion", Bone::kLeftHand).z(), 0.05);
  EXPECT_GT(moved("right_elbow_flexion", Bone::kRightHand).z(), 0.05);
  EXPECT_LT(moved("left_knee_flexion", Bone::kLeftFoot).z(), -0.05);
  EXPECT_LT(moved("right_knee_flexion", Bone::kRightFoot).z(), -0.05);
  // Hip flexion brings the knees forward; abduction takes them outward.
  EXPECT_GT(moved("left_hip_flexion", Bone::kLeftShank).z(), 0.05);
  EXPECT_GT(moved("right_hip_flexion", Bone::kRightShank).z(), 0.05);
  EXPECT_GT(moved("left_hip_abduction", Bone::kLeftShank).x(), 0.05);
  EXPECT_LT(moved("right_hip_abduction", Bone::kRightShank).x(), -0.05);
  // Shoulder abduction raises both arms.
  EXPECT_GT(moved("left_shoulder_abduction", Bone::kLeftHand).y(), 0.05);
  EXPECT_GT(moved("right_shoulder_abduction", Bone::kRightHand).y(), 0.05);
}

TEST(SkeletonTest, APoseLowersTheHandsAndKeepsBoneLengths) {
  const Skeleton skeleton;
  const PoseVector a_pose = APose(45.0);
  const auto ends = skeleton.EndPositions(a_pose);
  const Eigen::Vector3d shoulder = Joint(skeleton, a_pose, Bone::kLeftUpperArm);
  const Eigen::Vector3d hand = ends[static_cast<int>(Bone::kLeftHand)];
  const BodyShape& s = skeleton.shape();
  const double arm = s.upper_arm_length + s.forearm_length + s.hand_length;
  EXPECT_NEAR((hand - shoulder).norm(), arm, 1e-12);
  EXPECT_NEAR(shoulder.y() - hand.y(), arm * std::sin(std::numbers::pi / 4), 1e-12);
}

TEST(SkeletonTest, ScaledShapeKeepsProportionsAndRejectsBadLengths) {
  const BodyShape child = BodyShape().ScaledToHeight(1.2);
  EXPECT_NEAR(child.Height(), 1.2, 1e-12);
  EXPECT_NEAR(child.thigh_length / child.shank_length,
              BodyShape().thigh_length / BodyShape().shank_length, 1e-12);
  BodyShape bad;
  bad.forearm_length = -0.1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("forearm_length"), std::string::npos) << why;
  EXPECT_THROW(Skeleton{bad}, InputError);
}

TEST(SkeletonTest, ClampToLimitsHonoursEveryAxis) {
  PoseVector pose = PoseVector::Constant(10.0);
  const PoseVector clamped = ClampToLimits(pose);
  for (int d = 0; d < kNumDofs; ++d) {
    EXPECT_LE(clamped[d], Dofs()[d].upper);
    const bool limited = Dofs()[d].kind == DofKind::kRotation && std::isfinite(Dofs()[d].upper);
    if (limited) {
      EXPECT_LT(clamped[d], 10.0);
    }
  }
}

// The Jet instantiation differentiates the same code: compare with central
// differences on a random pose.
TEST(SkeletonTest, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, kNumDofs>;
  const Skeleton skeleton;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-0.6, 0.6);
  PoseVector pose;
  for (int d = 0; d < kNumDofs; ++d) pose[d] = angle(rng);

  std::array<Jet, kNumDofs> pose_jets;
  for (int d = 0; d < kNumDofs; ++d) pose_jets[d] = Jet(pose[d], d);
  std::array<Eigen::Matrix<Jet, 3, 1>, kNumBones> offsets;
  for (int b = 0; b < kNumBones; ++b) offsets[b] = skeleton.offsets()[b].cast<Jet>();
  std::array<RigidTransform<Jet>, kNumBones> world_from_bone;
  ComputeWorldFromBone<Jet>(offsets, pose_jets.data(), &world_from_bone);

  const double h = 1e-6;
  double worst = 0.0;
  for (int d = 0; d < kNumDofs; ++d) {
    PoseVector plus = pose, minus = pose;
    plus[d] += h;
    minus[d] -= h;
    const auto joints_plus = skeleton.JointPositions(plus);
    const auto joints_minus = skeleton.JointPositions(minus);
    for (int b = 0; b < kNumBones; ++b) {
      const Eigen::Vector3d numeric = (joints_plus[b] - joints_minus[b]) / (2 * h);
      for (int k = 0; k < 3; ++k) {
        worst = std::max(worst, std::abs(world_from_bone[b].translation[k].v[d] - numeric[k]));
      }
    }
  }
  EXPECT_LT(worst, 1e-7);
  // And the values agree with the double instantiation.
  const auto joints = skeleton.JointPositions(pose);
  for (int b = 0; b < kNumBones; ++b) {
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(world_from_bone[b].translation[k].a, joints[b][k], 1e-14);
  }
}

}  // namespace
}  // namespace scanimate::tracking
