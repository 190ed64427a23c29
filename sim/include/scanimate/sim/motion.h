#pragma once
// Motion for the simulated performer, on the template skeleton
// (tracking/skeleton.h): BVH clips (tracking/bvh.h) mapped onto it, resampled
// to the rig's frame rate, and a generated walk that needs no data
// (docs/motion.md). Writing a clip as BVH is tracking's
// (tracking/motion_clip.h).
//
// World frame throughout: the template's (metres, y up, floor y = 0, the
// body faces +z in the zero pose, its left is +x).
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/motion_clip.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::sim {

// A point of a BVH skeleton: a joint, or that joint's End Site.
struct BvhPoint {
  std::string joint;      // BVH joint name; empty: not set
  bool end_site = false;  // the joint's End Site rather than the joint
};

// Which BVH joints stand for the template skeleton's joints.
struct BvhMapping {
  // Per template bone: the BVH joint at the bone's near-end joint (the one
  // JointName(bone) names: "root", "spine", ..., "right_ankle").
  std::array<std::string, tracking::kNumBones> bvh_joint_for_bone;
  // For the leaf bones (head, hands, feet): the BVH point at the far end
  // (top of the head, hand tip, toe tip). Left empty for the other bones; an
  // empty entry of a leaf bone is filled by ImportBvh with the End Site below
  // the mapped joint farthest from it.
  std::array<BvhPoint, tracking::kNumBones> bvh_end_for_bone;
  // What DetectBvhMapping recognised (e.g. "names and spine chain"), or the
  // file a mapping was read from.
  std::string source;
};

// Recognises the template joints in a BVH hierarchy by name and structure:
// the head (a joint named *head*) and the spine chain from the root to it
// (spine, chest = where the arms branch off, neck = the head's parent), and
// per side (Left*, l*, L_*, *_L, *.L, mixamorig:Left*, ...) the leg and arm
// chains (UpLeg/Thigh/Hip, Leg/Knee/Shin, Foot/Ankle; Arm/Shldr/Shoulder,
// ForeArm/Elbow, Hand/Wrist). Covers the CMU (12_03), 3ds Max (131_01) and
// DAZ (60_10) hierarchies, Mixamo names and the template's own joint names
// (TemplateMotionToBvh); the tables are in docs/motion.md. Throws InputError
// listing the template joints it could not map.
BvhMapping DetectBvhMapping(const tracking::BvhMotion& motion);

// A mapping from JSON:
//   {"joints": {"root": "Hips", "spine": "Spine", ..., "right_ankle": "RightFoot"},
//    "ends": {"head": "Head/End Site", "left_hand": "LeftHandIndex1/End Site", ...}}
// "joints" keys are template joint or bone names (JointName / BoneName), all
// 16 required; "ends" (optional) keys are the leaf bones or their joints,
// values a BVH joint name with an optional "/End Site" suffix. Throws
// InputError naming the file and the key at fault.
BvhMapping ReadBvhMapping(const std::filesystem::path& path);

struct BvhImportOptions {
  // Standing height the BVH skeleton is scaled to, metres (the template
  // BodyShape derived from it has exactly this Height()).
  double performer_height_m = 1.75;
  // When set, this shape is used instead of one derived from the BVH's bone
  // lengths; the clip is scaled to its Height().
  std::optional<tracking::BodyShape> shape;
  // Clamp every angle to the template's joint limits (Dofs()). Without it
  // the angles are free; the hinges (elbows, knees) still bend the right way
  // because the fit matches their axes to the plane of the BVH limb.
  bool clamp_to_limits = false;
  // Weight of the pull towards the previous frame's pose (per radian, against
  // unit bone directions), which fixes twists the positions leave free.
  double smoothness = 0.02;

  bool IsValid(std::string* why) const;
};

// Template proportions from the BVH's rest-pose bone lengths (in the clip's
// up/left/forward frame), scaled so that Height() is `height_m`. The ankle
// height is the 5th percentile over the clip of the ankles' height above the
// floor (a flat foot), the foot keeps the BVH's ankle-to-toe distance. Lengths
// the BVH does not define well (heel, a root below the hips) come from the
// template's default proportions; none is below 1% of the height.
tracking::BodyShape BvhBodyShape(const tracking::BvhMotion& motion, const BvhMapping& mapping,
                                 double height_m);

// The mapped BVH points of every frame placed in the template's world as
// ImportBvh places them: scaled (template height / BVH standing height along
// the chain), rotated so the rest pose's up is +y and its left (left hip minus
// right hip) is +x, the hips' midpoint of frame 0 over the origin and the
// floor at y = 0: per frame, the height of the planted toe ends within
// about a second (capture floors are not level across the volume). Per frame: each bone's near-end
// joint
// ([bone]) and, for the leaf bones, their far end ([kNumBones + bone]; other entries are zero).
using MappedFrame = std::array<Eigen::Vector3d, 2 * tracking::kNumBones>;
std::vector<MappedFrame> MapBvhToTemplateWorld(const tracking::BvhMotion& motion,
                                               const BvhMapping& mapping,
                                               const BvhImportOptions& options = {});

// Fits the template skeleton to every frame of the clip: the pose whose bone
// directions (joint to child joint, the pelvis's left-right and up axes, the
// chest's shoulder line), elbow and knee axes (normal to the BVH limb's
// plane) and joint positions best match the mapped BVH points (Ceres, each
// frame started from the previous one; docs/motion.md gives the weights).
// The clip keeps its own heading; its frame rate is the BVH's. Throws
// InputError for invalid options, when a mapped joint is not in the BVH, a
// bone has no length or a fit diverges.
tracking::MotionClip ImportBvh(const tracking::BvhMotion& motion, const BvhMapping& mapping,
                               const BvhImportOptions& options = {});

// The clip at another frame rate, same duration (the last frame at or
// before the original's end): poses interpolated linearly per degree of
// freedom, after unwrapping the angles so no step exceeds half a turn.
tracking::MotionClip Resample(const tracking::MotionClip& clip, double fps);

struct WalkOptions {
  double duration_s = 12.0;    // clip length
  double fps = 25.0;           // frame rate
  double speed_m_s = 1.0;      // walking speed along the path
  double step_length_m = 0.6;  // distance between successive footprints
  double turn_radius_m = 0.8;  // the path is a circle this size around the origin (the
                               // default rig sees the whole body anywhere on it)
  unsigned seed = 1;           // turn direction, gait phase and small variations
  tracking::BodyShape shape;   // the walker

  bool IsValid(std::string* why) const;
};

// A walk round a circle centred on the origin (inside a 3 m circle by
// default), starting at (+-radius, 0) facing +z: the stance foot stays put
// on the floor (flat, then rolling over the toe tip), the swing foot clears
// it, the pelvis bobs, sways and turns with the steps, the arms swing
// opposite to the legs. Every pose is within the joint limits. Deterministic
// for a given seed. Throws InputError (the reason IsValid gives) for invalid options.
tracking::MotionClip GenerateWalk(const WalkOptions& options = {});

}  // namespace scanimate::sim
