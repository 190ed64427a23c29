#pragma once
// The per-frame tables of a motion of the template skeleton, as the
// simulator writes them into a session's groundtruth/ and the tracker into
// its output (docs/sessions.md, docs/track.md), so the two compare column by
// column:
//   poses.csv   frame_index, then the 39 degrees of freedom by name (Dofs() order)
//   joints.csv  frame_index, then x y z (metres, world) of the 16 joints
//               (JointName order: root_x, ..., right_ankle_z) and of the head
//               top, hand tips and toes (head_top_x, ..., right_toe_z)
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "scanimate/tracking/skeleton.h"

namespace scanimate::tracking {

// The leaf bones whose far ends follow the joints in joints.csv.
inline constexpr std::array<std::pair<Bone, std::string_view>, 5> kJointTableEndSites = {{
    {Bone::kHead, "head_top"},
    {Bone::kLeftHand, "left_hand_tip"},
    {Bone::kRightHand, "right_hand_tip"},
    {Bone::kLeftFoot, "left_toe"},
    {Bone::kRightFoot, "right_toe"},
}};

inline std::vector<std::string> PoseTableColumns() {
  std::vector<std::string> columns = {"frame_index"};
  for (const DofInfo& dof : Dofs()) columns.emplace_back(dof.name);
  return columns;
}

inline std::vector<std::string> JointTableColumns() {
  std::vector<std::string> columns = {"frame_index"};
  auto add = [&columns](std::string_view name) {
    for (const char* axis : {"_x", "_y", "_z"}) columns.push_back(std::string(name) + axis);
  };
  for (int bone = 0; bone < kNumBones; ++bone) add(JointName(bone));
  for (const auto& [bone, name] : kJointTableEndSites) add(name);
  return columns;
}

inline std::vector<double> PoseTableRow(std::int64_t frame, const PoseVector& pose) {
  std::vector<double> row = {static_cast<double>(frame)};
  row.insert(row.end(), pose.data(), pose.data() + kNumDofs);
  return row;
}

inline std::vector<double> JointTableRow(std::int64_t frame, const Skeleton& skeleton,
                                         const PoseVector& pose) {
  std::vector<double> row = {static_cast<double>(frame)};
  for (const Eigen::Vector3d& joint : skeleton.JointPositions(pose))
    row.insert(row.end(), {joint.x(), joint.y(), joint.z()});
  const auto ends = skeleton.EndPositions(pose);
  for (const auto& [bone, name] : kJointTableEndSites) {
    const Eigen::Vector3d& end = ends[static_cast<int>(bone)];
    row.insert(row.end(), {end.x(), end.y(), end.z()});
  }
  return row;
}

}  // namespace scanimate::tracking
