#pragma once
// What the BVH mapping, placement and import of motion.h share
// (bvh_mapping.cc, bvh_placement.cc, bvh_import.cc).
#include <algorithm>
#include <array>
#include <iterator>
#include <vector>

#include <Eigen/Core>

#include "scanimate/sim/motion.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::sim::internal {

inline constexpr int kLeafBones[] = {
    static_cast<int>(tracking::Bone::kHead), static_cast<int>(tracking::Bone::kLeftHand),
    static_cast<int>(tracking::Bone::kRightHand), static_cast<int>(tracking::Bone::kLeftFoot),
    static_cast<int>(tracking::Bone::kRightFoot)};

inline bool IsLeaf(int bone) {
  return std::find(std::begin(kLeafBones), std::end(kLeafBones), bone) != std::end(kLeafBones);
}

inline int B(tracking::Bone bone) { return static_cast<int>(bone); }

// True when `joint` is `ancestor` or below it.
bool IsDescendant(const tracking::BvhMotion& motion, int joint, int ancestor);

// The default far end of a leaf joint: its own End Site, else the End Site
// below it farthest from it in the rest pose; empty when there is none.
BvhPoint DefaultEnd(const tracking::BvhMotion& motion, const std::vector<Eigen::Vector3d>& rest,
                    int joint);

// How BVH points land in the template's world: rotated into its axes
// (file units, "aligned"), the frame's floor height subtracted, the
// start moved over the origin, scaled to metres.
struct Placement {
  tracking::BodyShape shape;
  double scale = 1.0;                                             // metres per file unit
  Eigen::Matrix3d world_from_file = Eigen::Matrix3d::Identity();  // rotation
  std::vector<double> floor_by_frame;                             // aligned floor height per frame
  Eigen::Vector3d start = Eigen::Vector3d::Zero();         // aligned hips' midpoint of frame 0
  std::array<int, 2 * tracking::kNumBones> point_index{};  // into BvhJointPositions; -1: none

  Eigen::Vector3d Place(const Eigen::Vector3d& file, int frame) const {
    Eigen::Vector3d aligned = world_from_file * file;
    aligned.y() -= floor_by_frame[frame];
    aligned.x() -= start.x();
    aligned.z() -= start.z();
    return scale * aligned;
  }
};

// The placement ImportBvh and MapBvhToTemplateWorld use; throws InputError
// for invalid options or an unusable mapping.
Placement ComputePlacement(const tracking::BvhMotion& motion, const BvhMapping& mapping,
                           const BvhImportOptions& options);

}  // namespace scanimate::sim::internal
