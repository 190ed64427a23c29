// BVH joint names onto the template skeleton: DetectBvhMapping, ReadBvhMapping.
#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "motion_internal.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
using internal::B;
using internal::DefaultEnd;
using internal::IsDescendant;
using internal::IsLeaf;
using internal::kLeafBones;
using tracking::Bone;
using tracking::BoneFromName;
using tracking::BoneName;
using tracking::BvhMotion;
using tracking::BvhRestPositions;
using tracking::JointName;
using tracking::kNumBones;

namespace {

// ---------------------------------------------------------------- names

// Lower case, without a namespace prefix ("mixamorig:") and separators.
std::string Normalize(std::string_view name) {
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  std::string out;
  for (char c : name) {
    if (c == ' ' || c == '_' || c == '.' || c == '-') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

enum class Side { kNone, kLeft, kRight };

const std::set<std::string>& LimbBases() {
  static const std::set<std::string> bases = {
      "upleg",     "upperleg",   "thigh",    "hip",     "femur",    "leg",     "lowerleg",
      "knee",      "shin",       "calf",     "tibia",   "foot",     "ankle",   "toebase",
      "toe",       "toes",       "ball",     "arm",     "upperarm", "shldr",   "shoulder",
      "humerus",   "forearm",    "lowerarm", "elbow",   "radius",   "hand",    "wrist",
      "collar",    "clavicle",   "hipjoint", "buttock", "thumb",    "fingers", "fingerbase",
      "handindex", "handindex1", "toeend",   "footend"};
  return bases;
}

// Side and the name's base ("LeftUpLeg" -> left, "upleg"; "lShin" -> left,
// "shin"; "hand_R" -> right, "hand").
std::pair<Side, std::string> SplitSide(std::string_view original) {
  std::string_view name = original;
  const std::size_t colon = name.rfind(':');
  if (colon != std::string_view::npos) name.remove_prefix(colon + 1);
  const std::string n = Normalize(name);
  auto starts = [&](std::string_view p) {
    return n.size() > p.size() && n.compare(0, p.size(), p) == 0;
  };
  auto ends = [&](std::string_view p) {
    return n.size() > p.size() && n.compare(n.size() - p.size(), p.size(), p) == 0;
  };
  if (starts("left")) return {Side::kLeft, n.substr(4)};
  if (starts("right")) return {Side::kRight, n.substr(5)};
  if (ends("left")) return {Side::kLeft, n.substr(0, n.size() - 4)};
  if (ends("right")) return {Side::kRight, n.substr(0, n.size() - 5)};
  if (n.size() > 1 && (n[0] == 'l' || n[0] == 'r') && LimbBases().count(n.substr(1)))
    return {n[0] == 'l' ? Side::kLeft : Side::kRight, n.substr(1)};
  // A trailing side letter after a separator: "hand_L", "hand.r".
  if (name.size() > 2) {
    const char last = static_cast<char>(std::tolower(static_cast<unsigned char>(name.back())));
    const char before = name[name.size() - 2];
    if ((last == 'l' || last == 'r') &&
        (before == '_' || before == '.' || before == ' ' || before == '-'))
      return {last == 'l' ? Side::kLeft : Side::kRight, n.substr(0, n.size() - 1)};
  }
  return {Side::kNone, n};
}

// The first joint of `side` whose base is the earliest of `bases` (below
// `below` when that is >= 0).
int FindLimbJoint(const BvhMotion& motion, Side side, std::initializer_list<std::string_view> bases,
                  int below) {
  for (std::string_view base : bases) {
    for (std::size_t j = 0; j < motion.joints.size(); ++j) {
      const auto [s, b] = SplitSide(motion.joints[j].name);
      if (s == side && b == base && (below < 0 || IsDescendant(motion, static_cast<int>(j), below)))
        return static_cast<int>(j);
    }
  }
  return -1;
}

}  // namespace

namespace internal {

bool IsDescendant(const BvhMotion& motion, int joint, int ancestor) {
  for (int j = joint; j >= 0; j = motion.joints[j].parent) {
    if (j == ancestor) return true;
  }
  return false;
}

// The End Site below `joint` farthest from it in the rest pose (the joint's
// own one counts); -1 when there is none.
int FarthestEndSite(const BvhMotion& motion, const std::vector<Eigen::Vector3d>& rest, int joint) {
  int best = -1;
  double best_distance = -1.0;
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    if (!motion.joints[j].has_end_site || !IsDescendant(motion, static_cast<int>(j), joint))
      continue;
    const int point = motion.EndSiteIndex(static_cast<int>(j));
    const double distance = (rest[point] - rest[joint]).norm();
    if (distance > best_distance) {
      best_distance = distance;
      best = static_cast<int>(j);
    }
  }
  return best;
}

BvhPoint DefaultEnd(const BvhMotion& motion, const std::vector<Eigen::Vector3d>& rest, int joint) {
  if (motion.joints[joint].has_end_site) return {motion.joints[joint].name, true};
  const int end = FarthestEndSite(motion, rest, joint);
  if (end >= 0) return {motion.joints[end].name, true};
  return {};
}

}  // namespace internal

// ---------------------------------------------------------------- mapping

BvhMapping DetectBvhMapping(const BvhMotion& motion) {
  BvhMapping mapping;
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  int head = -1;  // the BVH joint named *head*
  // The template's own names (a BVH written by TemplateMotionToBvh).
  bool all_template = true;
  for (int bone = 0; bone < kNumBones; ++bone)
    all_template = all_template && motion.FindJoint(JointName(bone)) >= 0;
  if (all_template) {
    for (int bone = 0; bone < kNumBones; ++bone) mapping.bvh_joint_for_bone[bone] = JointName(bone);
    mapping.source = "template joint names";
  } else {
    mapping.source = "names and spine chain";
    auto name = [&](int j) { return j >= 0 ? motion.joints[j].name : std::string(); };
    // Head and the spine chain from the root to it.
    for (std::size_t j = 0; j < motion.joints.size() && head < 0; ++j)
      if (Normalize(motion.joints[j].name) == "head") head = static_cast<int>(j);
    for (std::size_t j = 0; j < motion.joints.size() && head < 0; ++j) {
      const std::string n = Normalize(motion.joints[j].name);
      if (n.find("head") != std::string::npos && n.find("end") == std::string::npos &&
          n.find("top") == std::string::npos)
        head = static_cast<int>(j);
    }
    for (Side side : {Side::kLeft, Side::kRight}) {
      const bool left = side == Side::kLeft;
      const int hip =
          FindLimbJoint(motion, side, {"upleg", "upperleg", "thigh", "hip", "femur"}, -1);
      const int knee =
          FindLimbJoint(motion, side, {"leg", "lowerleg", "knee", "shin", "calf", "tibia"}, hip);
      const int ankle = FindLimbJoint(motion, side, {"foot", "ankle"}, knee);
      const int shoulder =
          FindLimbJoint(motion, side, {"arm", "upperarm", "shldr", "shoulder", "humerus"}, -1);
      const int elbow =
          FindLimbJoint(motion, side, {"forearm", "lowerarm", "elbow", "radius"}, shoulder);
      const int wrist = FindLimbJoint(motion, side, {"hand", "wrist"}, elbow);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftThigh : Bone::kRightThigh)] = name(hip);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftShank : Bone::kRightShank)] = name(knee);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftFoot : Bone::kRightFoot)] = name(ankle);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftUpperArm : Bone::kRightUpperArm)] =
          name(shoulder);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftForearm : Bone::kRightForearm)] = name(elbow);
      mapping.bvh_joint_for_bone[B(left ? Bone::kLeftHand : Bone::kRightHand)] = name(wrist);
    }
    if (head >= 0) {
      std::vector<int> path;
      for (int j = head; j >= 0; j = motion.joints[j].parent) path.insert(path.begin(), j);
      mapping.bvh_joint_for_bone[B(Bone::kPelvis)] = name(path.front());
      // Chest: the deepest joint of the path above the left shoulder.
      const int shoulder = motion.FindJoint(mapping.bvh_joint_for_bone[B(Bone::kLeftUpperArm)]);
      int chest_at = -1;
      for (std::size_t k = 1; k + 1 < path.size(); ++k) {
        if (shoulder >= 0 && IsDescendant(motion, shoulder, path[k]) && shoulder != path[k])
          chest_at = static_cast<int>(k);
      }
      if (chest_at > 0) {
        mapping.bvh_joint_for_bone[B(Bone::kChest)] = name(path[chest_at]);
        for (int k = 1; k < chest_at; ++k) {
          if ((rest[path[k]] - rest[path[0]]).norm() > 1e-9) {
            mapping.bvh_joint_for_bone[B(Bone::kAbdomen)] = name(path[k]);
            break;
          }
        }
        // Neck: the head's parent when it is above the chest, else the head.
        const int neck_at = static_cast<int>(path.size()) - 2 > chest_at
                                ? static_cast<int>(path.size()) - 2
                                : static_cast<int>(path.size()) - 1;
        mapping.bvh_joint_for_bone[B(Bone::kHead)] = name(path[neck_at]);
      }
    }
  }
  std::vector<std::string> missing;
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (mapping.bvh_joint_for_bone[bone].empty()) missing.emplace_back(JointName(bone));
  }
  // Leaf ends: the joint's End Site, else the farthest one below it.
  for (int bone : kLeafBones) {
    const int joint = motion.FindJoint(mapping.bvh_joint_for_bone[bone]);
    if (joint < 0 || !mapping.bvh_end_for_bone[bone].joint.empty()) continue;
    if (bone == B(Bone::kHead) && !motion.joints[joint].has_end_site && head >= 0) {
      BvhPoint& end = mapping.bvh_end_for_bone[bone];
      if (head != joint && motion.joints[head].has_end_site) end = {motion.joints[head].name, true};
      // A child of the head named *top* or *end* (Mixamo's HeadTop_End).
      for (std::size_t j = 0; j < motion.joints.size() && end.joint.empty(); ++j) {
        const std::string n = Normalize(motion.joints[j].name);
        if (motion.joints[j].parent == head &&
            (n.find("top") != std::string::npos || n.find("end") != std::string::npos))
          end = {motion.joints[j].name, false};
      }
      // No End Site on the head (DAZ: the eyes hang below it): the head
      // joint itself marks the head's direction.
      if (end.joint.empty() && head != joint) end = {motion.joints[head].name, false};
      if (!end.joint.empty()) continue;
    }
    mapping.bvh_end_for_bone[bone] = DefaultEnd(motion, rest, joint);
    if (mapping.bvh_end_for_bone[bone].joint.empty())
      missing.push_back(std::string(BoneName(bone)) + " end");
  }
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    std::string names;
    for (const auto& joint : motion.joints) names += (names.empty() ? "" : " ") + joint.name;
    throw InputError("BVH mapping: cannot map the template joints " + list +
                     " onto the BVH joints (" + names + "); give a mapping file");
  }
  return mapping;
}

BvhMapping ReadBvhMapping(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open mapping file");
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path.string() + ": not valid JSON: " + error.what());
  }
  auto fail = [&](const std::string& what) { throw InputError(path.string() + ": " + what); };
  if (!root.is_object()) fail("expected a JSON object");
  for (const auto& [key, value] : root.items()) {
    if (key != "joints" && key != "ends") fail("unknown key '" + key + "' (expected joints, ends)");
  }
  if (!root.contains("joints") || !root["joints"].is_object()) fail("'joints' must be an object");
  BvhMapping mapping;
  mapping.source = path.string();
  for (const auto& [key, value] : root["joints"].items()) {
    const int bone = BoneFromName(key);
    if (bone < 0) fail("joints: unknown template joint '" + key + "'");
    if (!value.is_string() || value.get<std::string>().empty())
      fail("joints." + key + ": expected a BVH joint name");
    mapping.bvh_joint_for_bone[bone] = value.get<std::string>();
  }
  std::string missing;
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (mapping.bvh_joint_for_bone[bone].empty())
      missing += (missing.empty() ? "" : ", ") + std::string(JointName(bone));
  }
  if (!missing.empty()) fail("joints: missing template joints " + missing);
  if (root.contains("ends")) {
    if (!root["ends"].is_object()) fail("'ends' must be an object");
    for (const auto& [key, value] : root["ends"].items()) {
      const int bone = BoneFromName(key);
      if (bone < 0 || !IsLeaf(bone))
        fail("ends: '" + key +
             "' is not a leaf bone (head, left_hand, right_hand, left_foot, right_foot)");
      if (!value.is_string() || value.get<std::string>().empty())
        fail("ends." + key + ": expected a BVH joint name");
      std::string name = value.get<std::string>();
      BvhPoint point{name, false};
      const std::string suffix = "/End Site";
      if (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
        point = {name.substr(0, name.size() - suffix.size()), true};
      mapping.bvh_end_for_bone[bone] = point;
    }
  }
  return mapping;
}

}  // namespace scanimate::sim
