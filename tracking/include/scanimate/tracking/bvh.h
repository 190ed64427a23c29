#pragma once
// Biovision hierarchy (BVH) motion files: reading, writing and forward
// kinematics, in the file's own units and axes (see sim/motion.h for the mapping
// onto the template skeleton).
//
// Conventions (those of the CMU, 3ds Max and DAZ exports and of Blender):
//  - a joint's transform in its parent is T(offset + position channels) * R,
//    R = R(c_1) * R(c_2) * ... over its rotation channels in the listed
//    order (so "Zrotation Xrotation Yrotation" is Rz * Rx * Ry), angles in
//    degrees, right-handed rotations about the parent-frame axes;
//  - channels: 0 to 6 per joint, any order, position channels allowed on
//    any joint (they add to the OFFSET);
//  - the rest pose is every channel at zero.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace scanimate::tracking {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// "Xposition", ..., "Zrotation".
std::string_view BvhChannelName(BvhChannel channel);

struct BvhJoint {
  std::string name;  // as in the file (may contain ':' or spaces)
  int parent = -1;   // index into BvhMotion::joints; -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in the parent's frame
  std::vector<BvhChannel> channels;                  // in file order
  int first_channel = 0;                             // column of channels[0] in BvhMotion::frames
  // The joint's End Site child (a BVH leaf), if it has one.
  bool has_end_site = false;
  Eigen::Vector3d end_offset = Eigen::Vector3d::Zero();  // in this joint's frame
};

struct BvhMotion {
  // In file order: parents come before their children.
  std::vector<BvhJoint> joints;
  double frame_time = 1.0 / 120.0;  // seconds
  // #frames by #channels (all joints' channels in joint order): degrees for
  // rotations, file units for positions.
  Eigen::MatrixXd frames;

  int NumFrames() const { return static_cast<int>(frames.rows()); }
  int NumChannels() const;
  int NumEndSites() const;
  // Index of the joint named `name` (exact match); -1 when there is none.
  int FindJoint(std::string_view name) const;
  // Index of joint `joint`'s End Site in the positions returned below
  // (joints.size() + its rank among the end sites); -1 when it has none.
  int EndSiteIndex(int joint) const;
};

// Throws InputError "<file>:<line>: <what>" for any syntax error, unknown
// keyword or channel name, channel count out of 0..6, a frame line with too
// few or too many numbers, a missing or extra frame and a truncated file.
// Accepts CRLF and LF line ends, tabs and blank lines.
BvhMotion ReadBvh(const std::filesystem::path& path);

// Writes atomically (a temporary file beside `path`, renamed over it). Numbers
// are written in their shortest exact (round-trip) form, so ReadBvh gives back
// exactly the same offsets and channel values. Throws InputError naming the
// file when it cannot be written, std::invalid_argument for an inconsistent
// motion (frames' column count, parent order).
void WriteBvh(const std::filesystem::path& path, const BvhMotion& motion);

// World transform of each joint (rotation and translation, file units) at
// `frame` (0 <= frame < NumFrames()); frame = -1 gives the rest pose.
std::vector<Eigen::Isometry3d> BvhWorldFromJoint(const BvhMotion& motion, int frame);

// World positions (file units) of every joint, in joint order, then of every
// End Site, in the order of their joints: joints.size() + NumEndSites()
// points. frame = -1 gives the rest pose.
std::vector<Eigen::Vector3d> BvhJointPositions(const BvhMotion& motion, int frame);
std::vector<Eigen::Vector3d> BvhRestPositions(const BvhMotion& motion);

// The up axis of the rest pose: the coordinate axis (+-x, +-y or +-z)
// nearest to the direction from the feet (joints named *foot*, *toe*,
// *ankle*) to the head (a joint named *head*, else *neck*); +y when those
// are not found.
Eigen::Vector3d BvhUpAxis(const BvhMotion& motion);

// Standing height of the rest pose along BvhUpAxis, file units: from the
// lowest point (joint or End Site, normally a toe or foot end) to the
// highest point of the head (the head joint, its descendants and End Sites).
// Throws InputError when the height is not positive.
double BvhStandingHeight(const BvhMotion& motion);

}  // namespace scanimate::tracking
