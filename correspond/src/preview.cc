#include "scanimate/correspond/preview.h"

#include <cmath>

#include "scanimate/retarget/retargeter.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::correspond {

using tracking::Bone;

namespace {

void Rotate(ArticulatedPose* pose, Bone bone, const Eigen::Vector3d& axis, double degrees) {
  pose->segment<3>(kRotationParam + 3 * static_cast<int>(bone)) =
      axis.normalized() * (degrees * M_PI / 180);
}

}  // namespace

std::vector<TestPose> TestPoses(const ArticulatedTemplate& body) {
  // Axes of the reference (y up, the body faces +z, its left is +x): about
  // +z lifts the left arm, about -z the right one; about +x swings a shank
  // back (a bent knee).
  std::vector<TestPose> poses;
  ArticulatedPose arms = body.ReferencePose();
  Rotate(&arms, Bone::kLeftUpperArm, Eigen::Vector3d::UnitZ(), 60);
  Rotate(&arms, Bone::kRightUpperArm, -Eigen::Vector3d::UnitZ(), 60);
  poses.push_back({"arms raised", arms});
  ArticulatedPose knee = body.ReferencePose();
  Rotate(&knee, Bone::kLeftThigh, -Eigen::Vector3d::UnitX(), 45);
  Rotate(&knee, Bone::kLeftShank, Eigen::Vector3d::UnitX(), 90);
  poses.push_back({"knee bent", knee});
  ArticulatedPose turn = body.ReferencePose();
  Rotate(&turn, Bone::kAbdomen, Eigen::Vector3d::UnitY(), 25);
  Rotate(&turn, Bone::kChest, Eigen::Vector3d::UnitY(), 20);
  Rotate(&turn, Bone::kHead, Eigen::Vector3d::UnitY(), 20);
  poses.push_back({"turn", turn});
  return poses;
}

std::vector<PreviewFrame> RetargetToTestPoses(const ArticulatedTemplate& body, const Mesh& scan,
                                              const retarget::Correspondences& correspondences) {
  retarget::RetargetOptions options;
  options.method = retarget::RetargetMethod::kDirect;
  retarget::Retargeter retargeter(scan, body.reference(), correspondences, options);
  std::vector<PreviewFrame> frames;
  for (const TestPose& test : TestPoses(body)) {
    retargeter.Reset();  // each pose on its own, not as a motion
    frames.push_back({test.name, retargeter.Deform(body.Pose(test.pose))});
  }
  return frames;
}

}  // namespace scanimate::correspond
