#pragma once
// Internal: fits template poses to point and direction targets (Ceres), for
// the BVH import and the generated walk.
#include <array>
#include <vector>

#include <Eigen/Core>

#include "scanimate/tracking/skeleton.h"

namespace scanimate::sim::internal {

// Points of the skeleton: bone b's joint is point b, the far end of a leaf
// bone b (Skeleton::EndPositions) is point kNumBones + b.
inline constexpr int kNumPoints = 2 * tracking::kNumBones;

struct PositionTerm {
  int point;
  Eigen::Vector3d target;  // world, metres
  double weight;           // per metre
};

// The unit direction from point `from` to point `to` should be `target`.
struct DirectionTerm {
  int from;
  int to;
  Eigen::Vector3d target;  // unit
  double weight;
};

// Bone `bone`'s frame maps its unit `axis` to the unit world `target`.
struct AxisTerm {
  int bone;
  Eigen::Vector3d axis;
  Eigen::Vector3d target;
  double weight;
};

class PoseFitter {
 public:
  explicit PoseFitter(const tracking::BodyShape& shape);

  std::vector<PositionTerm> positions;
  std::vector<DirectionTerm> directions;
  std::vector<AxisTerm> axes;
  // Pull towards `prior`, per degree of freedom (0: none).
  tracking::PoseVector prior = tracking::PoseVector::Zero();
  tracking::PoseVector prior_weight = tracking::PoseVector::Zero();
  // Bounds per degree of freedom (+-infinity: none).
  tracking::PoseVector lower;
  tracking::PoseVector upper;
  // Bones whose degrees of freedom stay as given.
  std::array<bool, tracking::kNumBones> fixed{};

  // Refines *pose (its start value) and returns the final cost.
  double Fit(tracking::PoseVector* pose) const;

  const tracking::BoneOffsets& offsets() const { return offsets_; }
  const tracking::BoneOffsets& end_offsets() const { return end_offsets_; }

 private:
  tracking::BoneOffsets offsets_;
  tracking::BoneOffsets end_offsets_;
};

// Points of a pose (kNumPoints; ends of non-leaf bones are their joints).
std::array<Eigen::Vector3d, kNumPoints> SkeletonPoints(const tracking::Skeleton& skeleton,
                                                       const tracking::PoseVector& pose);

}  // namespace scanimate::sim::internal
