#include "scanimate/tracking/motion_clip.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "testing/temp_folder.h"

namespace scanimate::tracking {
namespace {

// A clip of random poses within the joint limits, on a non-default body.
MotionClip RandomClip(int frames) {
  MotionClip clip;
  clip.fps = 30.0;
  clip.shape = BodyShape().ScaledToHeight(1.62);
  std::mt19937 rng(7);
  for (int f = 0; f < frames; ++f) {
    PoseVector pose = APose();
    for (int d = 0; d < kNumDofs; ++d) {
      const DofInfo& dof = Dofs()[d];
      if (dof.kind == DofKind::kTranslation) {
        pose[d] += std::uniform_real_distribution<double>(-0.5, 0.5)(rng);
      } else {
        pose[d] = std::uniform_real_distribution<double>(std::max(dof.lower, -3.0),
                                                         std::min(dof.upper, 3.0))(rng);
      }
    }
    clip.poses.push_back(pose);
  }
  return clip;
}

TEST(MotionClipTest, DurationIsFromTheFirstToTheLastFrame) {
  MotionClip clip = RandomClip(31);
  EXPECT_DOUBLE_EQ(clip.Duration(), 1.0);
  clip.poses.resize(1);
  EXPECT_EQ(clip.Duration(), 0.0);
}

TEST(MotionClipTest, ExportedBvhHasTheTemplateJointPositions) {
  const MotionClip clip = RandomClip(12);
  test_support::TempFolder folder("motion_clip");
  WriteBvh(folder / "clip.bvh", TemplateMotionToBvh(clip));
  const BvhMotion back = ReadBvh(folder / "clip.bvh");
  ASSERT_EQ(back.NumFrames(), clip.NumFrames());
  ASSERT_EQ(static_cast<int>(back.joints.size()), kNumBones);
  EXPECT_NEAR(back.frame_time, 1.0 / clip.fps, 1e-12);
  EXPECT_EQ(back.NumEndSites(), 5);  // head, hands, feet
  const Skeleton skeleton(clip.shape);
  for (int f = 0; f < back.NumFrames(); ++f) {
    const auto bvh = BvhJointPositions(back, f);
    const auto joints = skeleton.JointPositions(clip.poses[f]);
    const auto ends = skeleton.EndPositions(clip.poses[f]);
    for (int bone = 0; bone < kNumBones; ++bone) {
      EXPECT_EQ(back.joints[bone].name, JointName(bone));
      EXPECT_LE((bvh[bone] - joints[bone]).norm(), 1e-9) << "frame " << f << " bone " << bone;
      const int end = back.EndSiteIndex(bone);
      if (end >= 0) {
        EXPECT_LE((bvh[end] - ends[bone]).norm(), 1e-9) << "frame " << f;
      }
    }
  }
}

TEST(SkeletonTest, FootSoleIsOnTheFloorInTheZeroPose) {
  const Skeleton skeleton;
  const auto world_from_bone = skeleton.WorldFromBone(TPose());
  for (Bone foot : {Bone::kLeftFoot, Bone::kRightFoot}) {
    const auto sole = FootSolePoints(skeleton, world_from_bone, static_cast<int>(foot));
    EXPECT_NEAR(sole[0].y(), 0.0, 1e-12);  // heel
    EXPECT_NEAR(sole[1].y(), 0.0, 1e-12);  // toe tip
    EXPECT_NEAR(sole[1].z() - sole[0].z(),
                skeleton.shape().foot_length + skeleton.shape().heel_length, 1e-12);
  }
}

}  // namespace
}  // namespace scanimate::tracking
