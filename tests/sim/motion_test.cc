#include "scanimate/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/tracking/bvh.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::sim {
using tracking::BodyShape;
using tracking::Bone;
using tracking::BvhChannel;
using tracking::BvhJoint;
using tracking::BvhJointPositions;
using tracking::BvhMotion;
using tracking::ClampToLimits;
using tracking::FootSolePoints;
using tracking::JointName;
using tracking::kNumBones;
using tracking::MotionClip;
using tracking::PoseVector;
using tracking::ReadBvh;
using tracking::Skeleton;
using tracking::TemplateMotionToBvh;
using tracking::TPose;
using tracking::WriteBvh;

namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::TempFolder;

constexpr double kPi = std::numbers::pi;
int B(Bone bone) { return static_cast<int>(bone); }

fs::path Mocap(const std::string& name) { return fs::path(SCANIMATE_SHARED_DATA) / "mocap" / name; }

const char* const kClipFiles[] = {"12_03_walk.bvh", "131_01_start_walk_stop.bvh",
                                  "60_10_salsa.bvh"};

// Each clip read, mapped and imported once for the whole test binary.
struct ImportedClip {
  BvhMotion bvh;
  BvhMapping mapping;
  MotionClip clip;
  std::vector<MappedFrame> mapped;
};

const ImportedClip* Imported(const std::string& file) {
  static std::map<std::string, ImportedClip> cache;
  auto it = cache.find(file);
  if (it != cache.end()) return &it->second;
  if (!fs::exists(Mocap(file))) return nullptr;
  ImportedClip imported;
  imported.bvh = ReadBvh(Mocap(file));
  imported.mapping = DetectBvhMapping(imported.bvh);
  imported.clip = ImportBvh(imported.bvh, imported.mapping);
  imported.mapped = MapBvhToTemplateWorld(imported.bvh, imported.mapping);
  return &cache.emplace(file, std::move(imported)).first->second;
}

#define SKIP_WITHOUT_DATA(imported) \
  if (!(imported))                  \
  GTEST_SKIP() << "shared data absent: " << SCANIMATE_SHARED_DATA << "/mocap (see its README)"

double Percentile(std::vector<double> values, double fraction) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(fraction * (values.size() - 1))];
}

// Lowest sole point (heel or toe tip) of a foot.
double SoleHeight(const Skeleton& skeleton, const PoseVector& pose, int foot) {
  const auto sole = FootSolePoints(skeleton, skeleton.WorldFromBone(pose), foot);
  return std::min(sole[0].y(), sole[1].y());
}

TEST(MotionTest, DetectsTheMappingOfTheThreeCmuHierarchies) {
  struct Expected {
    const char* file;
    std::map<Bone, std::string> joints;
  };
  const Expected expected[] = {
      {"12_03_walk.bvh",
       {{Bone::kPelvis, "Hips"},
        {Bone::kAbdomen, "Spine"},
        {Bone::kChest, "Spine1"},
        {Bone::kHead, "Neck1"},
        {Bone::kLeftUpperArm, "LeftArm"},
        {Bone::kLeftForearm, "LeftForeArm"},
        {Bone::kLeftHand, "LeftHand"},
        {Bone::kRightThigh, "RightUpLeg"},
        {Bone::kRightShank, "RightLeg"},
        {Bone::kRightFoot, "RightFoot"}}},
      {"131_01_start_walk_stop.bvh",
       {{Bone::kPelvis, "Hips"},
        {Bone::kAbdomen, "Chest"},
        {Bone::kChest, "Chest2"},
        {Bone::kHead, "Neck"},
        {Bone::kLeftUpperArm, "LeftShoulder"},
        {Bone::kLeftForearm, "LeftElbow"},
        {Bone::kLeftThigh, "LeftHip"},
        {Bone::kLeftShank, "LeftKnee"},
        {Bone::kLeftFoot, "LeftAnkle"}}},
      {"60_10_salsa.bvh",
       {{Bone::kPelvis, "hip"},
        {Bone::kAbdomen, "abdomen"},
        {Bone::kChest, "chest"},
        {Bone::kHead, "neck"},
        {Bone::kRightUpperArm, "rShldr"},
        {Bone::kRightForearm, "rForeArm"},
        {Bone::kRightHand, "rHand"},
        {Bone::kLeftThigh, "lThigh"},
        {Bone::kLeftShank, "lShin"},
        {Bone::kLeftFoot, "lFoot"}}},
  };
  for (const Expected& e : expected) {
    if (!fs::exists(Mocap(e.file))) GTEST_SKIP() << "shared data absent";
    const BvhMotion motion = ReadBvh(Mocap(e.file));
    const BvhMapping mapping = DetectBvhMapping(motion);
    for (int bone = 0; bone < kNumBones; ++bone) {
      EXPECT_GE(motion.FindJoint(mapping.bvh_joint_for_bone[bone]), 0)
          << e.file << " " << JointName(bone);
    }
    for (const auto& [bone, name] : e.joints)
      EXPECT_EQ(mapping.bvh_joint_for_bone[B(bone)], name) << e.file << " " << JointName(B(bone));
  }
  if (!fs::exists(Mocap("12_03_walk.bvh"))) return;
  const BvhMapping cmu = DetectBvhMapping(ReadBvh(Mocap("12_03_walk.bvh")));
  EXPECT_EQ(cmu.bvh_end_for_bone[B(Bone::kLeftFoot)].joint, "LeftToeBase");
  EXPECT_TRUE(cmu.bvh_end_for_bone[B(Bone::kLeftFoot)].end_site);
  EXPECT_EQ(cmu.bvh_end_for_bone[B(Bone::kHead)].joint, "Head");
  EXPECT_EQ(cmu.bvh_end_for_bone[B(Bone::kLeftHand)].joint, "LeftHandIndex1");
  const BvhMapping daz = DetectBvhMapping(ReadBvh(Mocap("60_10_salsa.bvh")));
  EXPECT_EQ(daz.bvh_end_for_bone[B(Bone::kHead)].joint, "head");
  EXPECT_FALSE(daz.bvh_end_for_bone[B(Bone::kHead)].end_site);
}

// Renames every joint of a BVH.
BvhMotion Renamed(BvhMotion motion, const std::function<std::string(const std::string&)>& rename) {
  for (BvhJoint& joint : motion.joints) joint.name = rename(joint.name);
  return motion;
}

TEST(MotionTest, DetectsMixamoAndSuffixStyleNames) {
  if (!fs::exists(Mocap("12_03_walk.bvh"))) GTEST_SKIP() << "shared data absent";
  const BvhMotion cmu = ReadBvh(Mocap("12_03_walk.bvh"));
  const BvhMapping reference = DetectBvhMapping(cmu);
  const BvhMapping mixamo =
      DetectBvhMapping(Renamed(cmu, [](const std::string& n) { return "mixamorig:" + n; }));
  // "LeftUpLeg" -> "UpLeg_L", "RightArm" -> "Arm_R".
  const BvhMapping suffixed = DetectBvhMapping(Renamed(cmu, [](const std::string& n) {
    if (n.rfind("Left", 0) == 0) return n.substr(4) + "_L";
    if (n.rfind("Right", 0) == 0) return n.substr(5) + "_R";
    return n;
  }));
  for (int bone = 0; bone < kNumBones; ++bone) {
    EXPECT_EQ(mixamo.bvh_joint_for_bone[bone], "mixamorig:" + reference.bvh_joint_for_bone[bone]);
    const std::string& r = reference.bvh_joint_for_bone[bone];
    const std::string s = r.rfind("Left", 0) == 0    ? r.substr(4) + "_L"
                          : r.rfind("Right", 0) == 0 ? r.substr(5) + "_R"
                                                     : r;
    EXPECT_EQ(suffixed.bvh_joint_for_bone[bone], s) << JointName(bone);
  }
}

TEST(MotionTest, UnmappableJointsAreListed) {
  if (!fs::exists(Mocap("12_03_walk.bvh"))) GTEST_SKIP() << "shared data absent";
  const BvhMotion motion = Renamed(ReadBvh(Mocap("12_03_walk.bvh")), [](const std::string& n) {
    return n == "LeftForeArm" ? std::string("Joint17") : n == "RightUpLeg" ? "Joint3" : n;
  });
  const std::string message = InputErrorOf([&] { DetectBvhMapping(motion); });
  EXPECT_NE(message.find("left_elbow"), std::string::npos) << message;
  EXPECT_NE(message.find("right_hip"), std::string::npos) << message;
  EXPECT_EQ(message.find("left_knee"), std::string::npos) << message;
}

TEST(MotionTest, ReadsAMappingFile) {
  TempFolder folder("motion");
  const fs::path path = folder / "mapping.json";
  std::string joints;
  const std::string cmu[] = {"Hips",         "Spine",       "Spine1",    "Neck1",
                             "LeftArm",      "LeftForeArm", "LeftHand",  "RightArm",
                             "RightForeArm", "RightHand",   "LeftUpLeg", "LeftLeg",
                             "LeftFoot",     "RightUpLeg",  "RightLeg",  "RightFoot"};
  for (int bone = 0; bone < kNumBones; ++bone)
    joints += std::string(bone ? ", " : "") + "\"" + std::string(JointName(bone)) + "\": \"" +
              cmu[bone] + "\"";
  {
    std::ofstream out(path);
    out << "{\"joints\": {" << joints << "}, \"ends\": {\"left_foot\": \"LeftToeBase/End Site\"}}";
  }
  const BvhMapping mapping = ReadBvhMapping(path);
  EXPECT_EQ(mapping.bvh_joint_for_bone[B(Bone::kLeftForearm)], "LeftForeArm");
  EXPECT_EQ(mapping.bvh_end_for_bone[B(Bone::kLeftFoot)].joint, "LeftToeBase");
  EXPECT_TRUE(mapping.bvh_end_for_bone[B(Bone::kLeftFoot)].end_site);
  EXPECT_TRUE(mapping.bvh_end_for_bone[B(Bone::kHead)].joint.empty());
  if (fs::exists(Mocap("12_03_walk.bvh"))) {
    // Unset ends are filled as DetectBvhMapping would: the same import.
    BvhMotion motion = ReadBvh(Mocap("12_03_walk.bvh"));
    motion.frames.conservativeResize(30, Eigen::NoChange);
    const MotionClip from_file = ImportBvh(motion, mapping);
    const MotionClip detected = ImportBvh(motion, DetectBvhMapping(motion));
    for (int f = 0; f < 30; ++f)
      EXPECT_LT((from_file.poses[f] - detected.poses[f]).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Bad keys are named.
  {
    std::ofstream out(path);
    out << "{\"joints\": {" << joints << ", \"left_elbw\": \"X\"}}";
  }
  std::string message = InputErrorOf([&] { ReadBvhMapping(path); });
  EXPECT_NE(message.find("left_elbw"), std::string::npos) << message;
  EXPECT_NE(message.find("mapping.json"), std::string::npos) << message;
  {
    std::ofstream out(path);
    out << "{\"joints\": {\"root\": \"Hips\"}}";
  }
  message = InputErrorOf([&] { ReadBvhMapping(path); });
  EXPECT_NE(message.find("left_ankle"), std::string::npos) << message;
  // A mapped joint the BVH lacks.
  if (fs::exists(Mocap("12_03_walk.bvh"))) {
    BvhMapping wrong = mapping;
    wrong.bvh_joint_for_bone[B(Bone::kHead)] = "Nek1";
    message = InputErrorOf([&] { ImportBvh(ReadBvh(Mocap("12_03_walk.bvh")), wrong); });
    EXPECT_NE(message.find("Nek1"), std::string::npos) << message;
  }
}

TEST(MotionTest, ImportScalesToThePerformerHeight) {
  for (const char* file : kClipFiles) {
    const ImportedClip* imported = Imported(file);
    SKIP_WITHOUT_DATA(imported);
    EXPECT_NEAR(imported->clip.shape.Height(), 1.75, 1e-9) << file;
    EXPECT_NEAR(imported->clip.fps, 120.0, 0.01) << file;
    EXPECT_EQ(imported->clip.NumFrames(), imported->bvh.NumFrames()) << file;
    std::string why;
    EXPECT_TRUE(imported->clip.shape.IsValid(&why)) << file << ": " << why;
    // Proportions of a person: legs about half the height, arms spanning it.
    const BodyShape& s = imported->clip.shape;
    const double leg = s.thigh_length + s.shank_length + s.ankle_height;
    EXPECT_GT(leg / 1.75, 0.40) << file;
    EXPECT_LT(leg / 1.75, 0.60) << file;
    const double span =
        2 * (s.shoulder_half_width + s.upper_arm_length + s.forearm_length + s.hand_length);
    EXPECT_GT(span / 1.75, 0.8) << file;
    EXPECT_LT(span / 1.75, 1.2) << file;
  }
}

TEST(MotionTest, ImportCanClampToTheJointLimits) {
  if (!fs::exists(Mocap("60_10_salsa.bvh"))) GTEST_SKIP() << "shared data absent";
  BvhMotion motion = ReadBvh(Mocap("60_10_salsa.bvh"));
  motion.frames.conservativeResize(60, Eigen::NoChange);
  BvhImportOptions options;
  options.clamp_to_limits = true;
  const MotionClip clip = ImportBvh(motion, DetectBvhMapping(motion), options);
  for (const PoseVector& pose : clip.poses)
    EXPECT_LT((ClampToLimits(pose) - pose).cwiseAbs().maxCoeff(), 1e-9);
  options.performer_height_m = 0.0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("performer_height_m"), std::string::npos) << why;
  EXPECT_NE(InputErrorOf([&] {
              ImportBvh(motion, DetectBvhMapping(motion), options);
            }).find("performer_height_m"),
            std::string::npos);
}

// The template's joints follow the mapped BVH joints. Bound, for wrists and
// ankles, elbows and knees, hips: 95% of the frames within 2.5 cm, every frame
// within 5 cm (measured: 95% within 1.6 cm, worst 3.8 cm, at the elbows of
// 131_01 whose forearm twist the template's hinge cannot follow).
TEST(MotionTest, ImportReproducesTheClip) {
  for (const char* file : kClipFiles) {
    const ImportedClip* imported = Imported(file);
    SKIP_WITHOUT_DATA(imported);
    const Skeleton skeleton(imported->clip.shape);
    std::map<std::string, std::vector<double>> errors;
    for (int f = 0; f < imported->clip.NumFrames(); ++f) {
      const auto joints = skeleton.JointPositions(imported->clip.poses[f]);
      const MappedFrame& target = imported->mapped[f];
      for (Bone bone : {Bone::kLeftHand, Bone::kRightHand, Bone::kLeftFoot, Bone::kRightFoot})
        errors["wrists and ankles"].push_back((joints[B(bone)] - target[B(bone)]).norm());
      for (Bone bone :
           {Bone::kLeftForearm, Bone::kRightForearm, Bone::kLeftShank, Bone::kRightShank})
        errors["elbows and knees"].push_back((joints[B(bone)] - target[B(bone)]).norm());
      for (Bone bone : {Bone::kLeftThigh, Bone::kRightThigh})
        errors["hips"].push_back((joints[B(bone)] - target[B(bone)]).norm());
    }
    for (const auto& [what, e] : errors) {
      const double p50 = Percentile(e, 0.5), p95 = Percentile(e, 0.95), max = Percentile(e, 1.0);
      std::cout << file << " " << what << ": median " << p50 * 100 << " cm, 95% " << p95 * 100
                << " cm, max " << max * 100 << " cm\n";
      EXPECT_LT(p95, 0.025) << file << " " << what;
      EXPECT_LT(max, 0.05) << file << " " << what;
    }
  }
}

TEST(MotionTest, ExportedBvhHasTheTemplateJointPositions) {
  TempFolder folder("motion");
  for (const char* file : kClipFiles) {
    const ImportedClip* imported = Imported(file);
    SKIP_WITHOUT_DATA(imported);
    const fs::path path = folder / (std::string("template_") + file);
    WriteBvh(path, TemplateMotionToBvh(imported->clip));
    const BvhMotion back = ReadBvh(path);
    ASSERT_EQ(back.NumFrames(), imported->clip.NumFrames());
    ASSERT_EQ(static_cast<int>(back.joints.size()), kNumBones);
    EXPECT_NEAR(back.frame_time, 1.0 / imported->clip.fps, 1e-12);
    const Skeleton skeleton(imported->clip.shape);
    const double tolerance = 1e-6 * imported->clip.shape.Height();
    double worst = 0.0;
    for (int f = 0; f < back.NumFrames(); ++f) {
      const auto bvh = BvhJointPositions(back, f);
      const auto joints = skeleton.JointPositions(imported->clip.poses[f]);
      const auto ends = skeleton.EndPositions(imported->clip.poses[f]);
      for (int bone = 0; bone < kNumBones; ++bone) {
        EXPECT_EQ(back.joints[bone].name, JointName(bone));
        worst = std::max(worst, (bvh[bone] - joints[bone]).norm());
        const int end = back.EndSiteIndex(bone);
        if (end >= 0) worst = std::max(worst, (bvh[end] - ends[bone]).norm());
      }
    }
    EXPECT_LE(worst, tolerance) << file;
    std::cout << file << ": export round trip worst " << worst << " m\n";
  }
}

// Footfalls: runs of at least 0.1 s where a foot's ankle moves slower than
// 0.3 m/s and its sole is no higher than the other foot's (plus 3 cm); their
// mean ankle positions. Heights play no part, so the floor can be checked.
struct Footfall {
  int foot;
  int mid_frame;
  Eigen::Vector3d ankle;
};
std::vector<Footfall> Footfalls(const MotionClip& clip) {
  const Skeleton skeleton(clip.shape);
  std::vector<Footfall> footfalls;
  for (int foot : {B(Bone::kLeftFoot), B(Bone::kRightFoot)}) {
    const int other = foot == B(Bone::kLeftFoot) ? B(Bone::kRightFoot) : B(Bone::kLeftFoot);
    int start = -1;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int f = 1; f <= clip.NumFrames(); ++f) {
      bool planted = false;
      Eigen::Vector3d ankle = Eigen::Vector3d::Zero();
      if (f < clip.NumFrames()) {
        ankle = skeleton.JointPositions(clip.poses[f])[foot];
        const Eigen::Vector3d before = skeleton.JointPositions(clip.poses[f - 1])[foot];
        planted = (ankle - before).norm() * clip.fps < 0.3 &&
                  SoleHeight(skeleton, clip.poses[f], foot) <
                      SoleHeight(skeleton, clip.poses[f], other) + 0.03;
      }
      if (planted) {
        if (start < 0) start = f, sum.setZero();
        sum += ankle;
      } else if (start >= 0) {
        if (f - start >= 0.1 * clip.fps)
          footfalls.push_back({foot, (start + f - 1) / 2, sum / (f - start)});
        start = -1;
      }
    }
  }
  std::sort(footfalls.begin(), footfalls.end(),
            [](const Footfall& a, const Footfall& b) { return a.mid_frame < b.mid_frame; });
  return footfalls;
}

// Steps: between successive footfalls of opposite feet, along the line of
// progress (the horizontal direction from one to the next).
std::vector<double> StepLengths(const std::vector<Footfall>& footfalls) {
  std::vector<double> steps;
  for (std::size_t k = 1; k < footfalls.size(); ++k) {
    if (footfalls[k].foot == footfalls[k - 1].foot) continue;
    const Eigen::Vector3d d = footfalls[k].ankle - footfalls[k - 1].ankle;
    steps.push_back(std::hypot(d.x(), d.z()));
  }
  return steps;
}

TEST(MotionTest, WalkClipsStandOnTheFloorWithHumanSteps) {
  for (const char* file : {"12_03_walk.bvh", "131_01_start_walk_stop.bvh"}) {
    const ImportedClip* imported = Imported(file);
    SKIP_WITHOUT_DATA(imported);
    const MotionClip& clip = imported->clip;
    const Skeleton skeleton(clip.shape);
    const std::vector<Footfall> footfalls = Footfalls(clip);
    ASSERT_GE(footfalls.size(), 5u) << file;
    std::cout << file << ": footfalls (frame, foot, mid-stance sole height cm):";
    for (const Footfall& footfall : footfalls) {
      const double sole = SoleHeight(skeleton, clip.poses[footfall.mid_frame], footfall.foot);
      std::cout << " (" << footfall.mid_frame << ", " << JointName(footfall.foot) << ", "
                << sole * 100 << ")";
      EXPECT_LT(std::abs(sole), 0.05) << file << " frame " << footfall.mid_frame;
    }
    const std::vector<double> steps = StepLengths(footfalls);
    std::cout << "\n" << file << ": steps (m):";
    for (double s : steps) std::cout << " " << s;
    std::cout << "\n";
    ASSERT_GE(steps.size(), 3u) << file;
    const double median = Percentile(steps, 0.5);
    EXPECT_GE(median, 0.4) << file;
    EXPECT_LE(median, 0.9) << file;
  }
}

// Conjugates a BVH by a signed axis permutation Q (world' = Q world):
// offsets and positions rotate, each rotation channel moves to its new axis.
BvhMotion Rotated(BvhMotion motion, const Eigen::Matrix3d& Q) {
  for (BvhJoint& joint : motion.joints) {
    joint.offset = Q * joint.offset;
    joint.end_offset = Q * joint.end_offset;
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      const int code = static_cast<int>(joint.channels[c]);
      const int axis = code % 3;
      Eigen::Index to;
      Q.col(axis).cwiseAbs().maxCoeff(&to);
      const double sign = Q(to, axis);
      joint.channels[c] = static_cast<BvhChannel>(code - axis + to);
      motion.frames.col(joint.first_channel + c) *= sign;
    }
  }
  return motion;
}

TEST(MotionTest, ZUpAndTurnedClipsImportTheSame) {
  // The generated walk, written as BVH (y up, facing +z), then the same
  // turned to z up and facing -x: all three import to the same poses.
  WalkOptions options;
  options.duration_s = 2.0;
  const MotionClip walk = GenerateWalk(options);
  const BvhMotion bvh = TemplateMotionToBvh(walk);
  Eigen::Matrix3d z_up;  // y -> z, z -> -y
  z_up << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  Eigen::Matrix3d turned;  // about y: z -> -x, x -> z
  turned << 0, 0, -1, 0, 1, 0, 1, 0, 0;
  BvhImportOptions import_options;
  import_options.shape = walk.shape;
  const Skeleton skeleton(walk.shape);
  const BvhMotion variants[] = {bvh, Rotated(bvh, z_up), Rotated(bvh, turned * z_up)};
  const auto first = skeleton.JointPositions(walk.poses[0]);
  const Eigen::Vector3d start = 0.5 * (first[B(Bone::kLeftThigh)] + first[B(Bone::kRightThigh)]);
  for (const BvhMotion& variant : variants) {
    EXPECT_EQ(DetectBvhMapping(variant).source, "template joint names");
    const MotionClip clip = ImportBvh(variant, DetectBvhMapping(variant), import_options);
    ASSERT_EQ(clip.NumFrames(), walk.NumFrames());
    double worst = 0.0;
    for (int f = 0; f < walk.NumFrames(); ++f) {
      const auto a = skeleton.JointPositions(walk.poses[f]);
      const auto b = skeleton.JointPositions(clip.poses[f]);
      for (int bone = 0; bone < kNumBones; ++bone) {
        // The import puts the start over the origin.
        const Eigen::Vector3d shift(start.x(), 0.0, start.z());
        worst = std::max(worst, (a[bone] - shift - b[bone]).norm());
      }
    }
    EXPECT_LT(worst, 0.005);
    std::cout << "re-import worst " << worst << " m\n";
  }
}

TEST(MotionTest, ResampleKeepsDurationAndPaths) {
  const ImportedClip* imported = Imported("12_03_walk.bvh");
  SKIP_WITHOUT_DATA(imported);
  const MotionClip& clip = imported->clip;
  const MotionClip resampled = Resample(clip, 25.0);
  EXPECT_EQ(resampled.fps, 25.0);
  EXPECT_NEAR(resampled.Duration(), clip.Duration(), 1.0 / 25.0);
  EXPECT_LE(resampled.Duration(), clip.Duration() + 1e-9);
  const Skeleton skeleton(clip.shape);
  double worst_common = 0.0, worst_between = 0.0;
  for (int k = 0; k < resampled.NumFrames(); ++k) {
    const double u = k / 25.0 * clip.fps;  // source frame
    const auto joints = skeleton.JointPositions(resampled.poses[k]);
    const int i = static_cast<int>(std::floor(u + 1e-9));
    const double w = u - i;
    const auto a = skeleton.JointPositions(clip.poses[i]);
    const auto b = skeleton.JointPositions(clip.poses[std::min(i + 1, clip.NumFrames() - 1)]);
    for (int bone = 0; bone < kNumBones; ++bone) {
      const double e = (joints[bone] - ((1 - w) * a[bone] + w * b[bone])).norm();
      if (w < 1e-9)
        worst_common = std::max(worst_common, (joints[bone] - a[bone]).norm());
      else
        worst_between = std::max(worst_between, e);
    }
  }
  EXPECT_LT(worst_common, 1e-9);  // common times: the same poses
  EXPECT_LT(worst_between, 0.005);
  // Upsampling then back is the identity at the original times.
  const MotionClip up = Resample(resampled, 100.0);
  const MotionClip down = Resample(up, 25.0);
  ASSERT_EQ(down.NumFrames(), resampled.NumFrames());
  for (int k = 0; k < down.NumFrames(); ++k)
    EXPECT_LT((down.poses[k] - resampled.poses[k]).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(MotionTest, ResampleUnwrapsAngles) {
  MotionClip clip;
  clip.fps = 1.0;
  PoseVector a = TPose(), b = TPose();
  a[3] = kPi - 0.1;
  b[3] = -kPi + 0.1;  // a small turn across +-pi
  clip.poses = {a, b};
  const MotionClip resampled = Resample(clip, 2.0);
  ASSERT_EQ(resampled.NumFrames(), 3);
  EXPECT_NEAR(resampled.poses[1][3], kPi, 1e-12);
}

// ---------------------------------------------------------------- walk

class WalkTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { walk_ = new MotionClip(GenerateWalk(WalkOptions())); }
  static void TearDownTestSuite() { delete walk_; }
  static const MotionClip& walk() { return *walk_; }
  static MotionClip* walk_;
};
MotionClip* WalkTest::walk_ = nullptr;

TEST_F(WalkTest, LastsTenSecondsAtTheRigRate) {
  EXPECT_EQ(walk().fps, 25.0);
  EXPECT_GE(walk().Duration(), 10.0);
  EXPECT_EQ(walk().NumFrames(), 301);
}

TEST_F(WalkTest, StanceFootStaysPlanted) {
  const Skeleton skeleton(walk().shape);
  double lowest = 1e9, highest = -1e9, worst_slide = 0.0;
  int stance_frames = 0;
  for (int f = 0; f < walk().NumFrames(); ++f) {
    const PoseVector& pose = walk().poses[f];
    const double left = SoleHeight(skeleton, pose, B(Bone::kLeftFoot));
    const double right = SoleHeight(skeleton, pose, B(Bone::kRightFoot));
    lowest = std::min({lowest, left, right});
    highest = std::max(highest, std::min(left, right));
    // Sliding: a foot on the floor in two frames keeps its toe tip.
    if (f == 0) continue;
    for (int foot : {B(Bone::kLeftFoot), B(Bone::kRightFoot)}) {
      const auto now = skeleton.EndPositions(pose)[foot];
      const auto before = skeleton.EndPositions(walk().poses[f - 1])[foot];
      if (now.y() < 0.01 && before.y() < 0.01) {
        ++stance_frames;
        worst_slide = std::max(worst_slide, std::hypot(now.x() - before.x(), now.z() - before.z()));
      }
    }
  }
  std::cout << "walk: soles " << lowest * 100 << " .. " << highest * 100 << " cm, slide "
            << worst_slide * 1000 << " mm/frame over " << stance_frames << " stance frames\n";
  EXPECT_GT(lowest, -0.02);
  EXPECT_LT(highest, 0.02);
  EXPECT_GT(stance_frames, walk().NumFrames());  // over half the time per foot
  EXPECT_LT(worst_slide, 0.005);
}

TEST_F(WalkTest, TurnsRoundACircleInsideTheVolume) {
  const Skeleton skeleton(walk().shape);
  double min_yaw = 1e9, max_yaw = -1e9, max_radius = 0.0;
  for (const PoseVector& pose : walk().poses) {
    min_yaw = std::min(min_yaw, pose[3]);
    max_yaw = std::max(max_yaw, pose[3]);
    const auto joints = skeleton.JointPositions(pose);
    for (const auto& p : joints) max_radius = std::max(max_radius, std::hypot(p.x(), p.z()));
  }
  EXPECT_GT(max_yaw - min_yaw, kPi / 2);
  EXPECT_LT(max_radius, 1.5);
  const std::vector<Footfall> footfalls = Footfalls(walk());
  for (std::size_t k = 1; k < footfalls.size(); ++k)
    EXPECT_NE(footfalls[k].foot, footfalls[k - 1].foot);
  const std::vector<double> steps = StepLengths(footfalls);
  ASSERT_GE(steps.size(), 10u);
  EXPECT_NEAR(Percentile(steps, 0.5), 0.6, 0.08);
}

TEST_F(WalkTest, ArmsSwingOppositeToLegsWithinLimits) {
  const Skeleton skeleton(walk().shape);
  std::vector<double> arms, legs;
  for (const PoseVector& pose : walk().poses) {
    const auto world = skeleton.WorldFromBone(pose);
    const Eigen::Vector3d forward = world[0].rotation * Eigen::Vector3d::UnitZ();
    arms.push_back((world[B(Bone::kLeftHand)].translation - world[B(Bone::kRightHand)].translation)
                       .dot(forward));
    legs.push_back((world[B(Bone::kLeftFoot)].translation - world[B(Bone::kRightFoot)].translation)
                       .dot(forward));
    EXPECT_LT((ClampToLimits(pose) - pose).cwiseAbs().maxCoeff(), 1e-9);
  }
  double sa = 0, sl = 0, saa = 0, sll = 0, sal = 0;
  const double n = static_cast<double>(arms.size());
  for (std::size_t k = 0; k < arms.size(); ++k) {
    sa += arms[k], sl += legs[k], saa += arms[k] * arms[k], sll += legs[k] * legs[k];
    sal += arms[k] * legs[k];
  }
  const double correlation = (sal / n - sa / n * sl / n) /
                             std::sqrt((saa / n - sa / n * sa / n) * (sll / n - sl / n * sl / n));
  std::cout << "walk: arm-leg correlation " << correlation << "\n";
  EXPECT_LT(correlation, -0.8);
  // Wrist amplitude: a visible swing.
  EXPECT_GT(Percentile(arms, 0.95) - Percentile(arms, 0.05), 0.2);
}

TEST_F(WalkTest, DeterministicFromTheSeed) {
  const MotionClip again = GenerateWalk(WalkOptions());
  ASSERT_EQ(again.NumFrames(), walk().NumFrames());
  for (int f = 0; f < walk().NumFrames(); ++f) EXPECT_EQ(again.poses[f], walk().poses[f]);
  WalkOptions other;
  other.seed = 7;
  other.duration_s = 1.0;
  const MotionClip different = GenerateWalk(other);
  EXPECT_GT((different.poses[10] - walk().poses[10]).cwiseAbs().maxCoeff(), 1e-3);
  WalkOptions bad;
  bad.fps = 0.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("fps"), std::string::npos);
  EXPECT_NE(InputErrorOf([&] { GenerateWalk(bad); }).find("fps"), std::string::npos);
}

}  // namespace
}  // namespace scanimate::sim
