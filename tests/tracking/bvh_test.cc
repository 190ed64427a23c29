#include "scanimate/tracking/bvh.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::tracking {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::TempFolder;

fs::path Mocap(const std::string& name) { return fs::path(SCANIMATE_SHARED_DATA) / "mocap" / name; }

struct ClipFacts {
  const char* file;
  int joints;
  int frames;
  const char* root;
};
constexpr ClipFacts kClips[] = {
    {"12_03_walk.bvh", 31, 566, "Hips"},
    {"131_01_start_walk_stop.bvh", 31, 994, "Hips"},
    {"60_10_salsa.bvh", 43, 1197, "hip"},
};

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// Two joints: a root with an unusual channel order and a child with six
// channels (position channels on a non-root joint), CRLF line ends and tabs.
const char* kSmallBvh =
    "HIERARCHY\r\n"
    "ROOT Root\r\n"
    "{\r\n"
    "\tOFFSET 1 2 3\r\n"
    "\tCHANNELS 6 Yrotation Xposition Zposition Yposition Xrotation Zrotation\r\n"
    "\tJOINT Child Joint\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 2 0\r\n"
    "\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 0 1\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames: 2\r\n"
    "Frame Time: 0.04\r\n"
    "0 0 0 0 0 0 0 0 0 0 0 0\r\n"
    "\r\n"
    "90 10 0 0 0 0\t0 0 0 90 0 0\r\n";

TEST(BvhTest, ReadsAnyChannelOrderCrlfAndPositionChannelsOnJoints) {
  TempFolder folder("bvh");
  const fs::path path = folder / "small.bvh";
  WriteText(path, kSmallBvh);
  const BvhMotion motion = ReadBvh(path);
  ASSERT_EQ(motion.joints.size(), 2u);
  EXPECT_EQ(motion.joints[1].name, "Child Joint");
  EXPECT_EQ(motion.joints[1].parent, 0);
  EXPECT_EQ(motion.joints[1].first_channel, 6);
  EXPECT_EQ(motion.NumChannels(), 12);
  EXPECT_EQ(motion.NumFrames(), 2);
  EXPECT_DOUBLE_EQ(motion.frame_time, 0.04);
  ASSERT_EQ(motion.joints[0].channels.size(), 6u);
  EXPECT_EQ(motion.joints[0].channels[0], BvhChannel::kYrotation);
  EXPECT_EQ(motion.joints[0].channels[3], BvhChannel::kYposition);
  EXPECT_TRUE(motion.joints[1].has_end_site);
  EXPECT_EQ(motion.EndSiteIndex(1), 2);
  EXPECT_EQ(motion.EndSiteIndex(0), -1);

  const auto rest = BvhJointPositions(motion, 0);
  ASSERT_EQ(rest.size(), 3u);
  EXPECT_TRUE(rest[0].isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(rest[1].isApprox(Eigen::Vector3d(1, 4, 3)));
  EXPECT_TRUE(rest[2].isApprox(Eigen::Vector3d(1, 4, 4)));
  // Frame 1: root turned 90 degrees about y and moved 10 along x; the child
  // turned 90 about its z: its End Site (0, 0, 1) stays on the z axis of the
  // child, which the root's y turn maps to +x.
  const auto posed = BvhJointPositions(motion, 1);
  EXPECT_LT((posed[0] - Eigen::Vector3d(11, 2, 3)).norm(), 1e-12);
  EXPECT_LT((posed[1] - Eigen::Vector3d(11, 4, 3)).norm(), 1e-12);
  EXPECT_LT((posed[2] - Eigen::Vector3d(12, 4, 3)).norm(), 1e-12);
}

TEST(BvhTest, ReadsTheCmuClips) {
  for (const ClipFacts& clip : kClips) {
    const fs::path path = Mocap(clip.file);
    if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
    const BvhMotion motion = ReadBvh(path);
    EXPECT_EQ(static_cast<int>(motion.joints.size()), clip.joints) << clip.file;
    EXPECT_GT(motion.NumEndSites(), 4) << clip.file;
    EXPECT_EQ(motion.NumFrames(), clip.frames) << clip.file;
    EXPECT_NEAR(motion.frame_time, 1.0 / 120.0, 1e-5) << clip.file;
    EXPECT_EQ(motion.joints[0].name, clip.root) << clip.file;
    EXPECT_EQ(motion.joints[0].channels.size(), 6u) << clip.file;
    EXPECT_EQ(motion.frames.cols(), motion.NumChannels()) << clip.file;
    EXPECT_TRUE(BvhUpAxis(motion).isApprox(Eigen::Vector3d::UnitY())) << clip.file;
    EXPECT_GT(BvhStandingHeight(motion), 0.0) << clip.file;
  }
  const fs::path path = Mocap("131_01_start_walk_stop.bvh");
  if (!fs::exists(path)) return;
  // Its arm joints use another rotation order than its legs.
  const BvhMotion motion = ReadBvh(path);
  const int shoulder = motion.FindJoint("LeftShoulder");
  ASSERT_GE(shoulder, 0);
  EXPECT_EQ(motion.joints[shoulder].channels[1], BvhChannel::kXrotation);
  const int knee = motion.FindJoint("LeftKnee");
  ASSERT_GE(knee, 0);
  EXPECT_EQ(motion.joints[knee].channels[1], BvhChannel::kYrotation);
}

TEST(BvhTest, StandingHeightIsInTheFileUnits) {
  // CMU (inches-based scale, about 25 units), DAZ (metres, eye height ~1.6).
  const fs::path cmu = Mocap("12_03_walk.bvh");
  const fs::path daz = Mocap("60_10_salsa.bvh");
  if (!fs::exists(cmu) || !fs::exists(daz)) GTEST_SKIP() << "shared data absent";
  const double cmu_height = BvhStandingHeight(ReadBvh(cmu));
  const double daz_height = BvhStandingHeight(ReadBvh(daz));
  RecordProperty("cmu_height", std::to_string(cmu_height));
  RecordProperty("daz_height", std::to_string(daz_height));
  EXPECT_GT(cmu_height, 20.0);
  EXPECT_LT(cmu_height, 35.0);
  EXPECT_GT(daz_height, 1.0);
  EXPECT_LT(daz_height, 2.0);
}

TEST(BvhTest, WriteThenReadReproducesJointPositions) {
  TempFolder folder("bvh");
  for (const ClipFacts& clip : kClips) {
    const fs::path path = Mocap(clip.file);
    if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
    const BvhMotion motion = ReadBvh(path);
    const fs::path copy = folder / clip.file;
    WriteBvh(copy, motion);
    const BvhMotion back = ReadBvh(copy);
    ASSERT_EQ(back.joints.size(), motion.joints.size());
    ASSERT_EQ(back.NumFrames(), motion.NumFrames());
    EXPECT_EQ(back.frames, motion.frames) << clip.file;  // shortest exact form
    const double tolerance = 1e-6 * BvhStandingHeight(motion);
    double worst = 0.0;
    for (int f = 0; f < motion.NumFrames(); ++f) {
      const auto a = BvhJointPositions(motion, f);
      const auto b = BvhJointPositions(back, f);
      ASSERT_EQ(a.size(), b.size());
      for (std::size_t p = 0; p < a.size(); ++p) worst = std::max(worst, (a[p] - b[p]).norm());
    }
    EXPECT_LE(worst, tolerance) << clip.file;
  }
  // Atomic write: nothing but the written files is left in the folder.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(folder.path())) {
    EXPECT_EQ(entry.path().extension(), ".bvh") << entry.path();
    ++files;
  }
  EXPECT_GT(files, 0);
}

TEST(BvhTest, WriteFailsOnAMissingFolder) {
  TempFolder folder("bvh");
  WriteText(folder / "small.bvh", kSmallBvh);
  const BvhMotion motion = ReadBvh(folder / "small.bvh");
  const std::string message = InputErrorOf([&] { WriteBvh(folder / "no" / "such.bvh", motion); });
  EXPECT_NE(message.find("such.bvh"), std::string::npos) << message;
}

// The message of ReadBvh on `text`, which must name the file and `line`.
void ExpectErrorAtLine(const std::string& text, int line, const std::string& part) {
  TempFolder folder("bvh");
  const fs::path path = folder / "12_03_walk.bvh";
  WriteText(path, text);
  const std::string message = InputErrorOf([&] { ReadBvh(path); });
  EXPECT_NE(message.find("12_03_walk.bvh:" + std::to_string(line) + ":"), std::string::npos)
      << message;
  EXPECT_NE(message.find(part), std::string::npos) << message;
}

TEST(BvhTest, BadFilesNameTheFileAndLine) {
  const std::string good = kSmallBvh;
  // A truncated hierarchy (cut after the child's OFFSET, line 8).
  ExpectErrorAtLine(good.substr(0, good.find("\t\tCHANNELS")), 8, "end of file");
  // A truncated frame block: the last frame line cut short (line 21).
  ExpectErrorAtLine(good.substr(0, good.size() - 8), 21, "expected 12");
  // A truncated frame block: the last frame line missing.
  ExpectErrorAtLine(good.substr(0, good.rfind("90 10")), 19, "only 1 frame");
  // A frame line with too many numbers (line 19).
  {
    std::string text = good;
    text.replace(text.find("0 0 0 0 0 0 0 0 0 0 0 0"), 1, "0 7");
    ExpectErrorAtLine(text, 19, "more than the 12");
  }
  // An unknown channel name (line 5).
  {
    std::string text = good;
    text.replace(text.find("Xrotation Zrotation"), 9, "Wrotation");
    ExpectErrorAtLine(text, 5, "unknown channel 'Wrotation'");
  }
  // A missing brace (line 7).
  {
    std::string text = good;
    text.erase(text.find("\t{\r\n\t\tOFFSET") + 1, 1);
    ExpectErrorAtLine(text, 8, "expected '{'");
  }
  // A channel count out of range (line 9).
  {
    std::string text = good;
    text.replace(text.find("CHANNELS 6 X"), 10, "CHANNELS 7");
    ExpectErrorAtLine(text, 9, "channel count");
  }
  // Not a number in a frame (line 21).
  {
    std::string text = good;
    text.replace(text.find("90 10"), 2, "9x");
    ExpectErrorAtLine(text, 21, "expected a number");
  }
  // More frame lines than declared (line 22).
  ExpectErrorAtLine(good + "0 0 0 0 0 0 0 0 0 0 0 0\n", 22, "more frame lines");
  // A real file cut in the middle of its frames.
  const fs::path path = Mocap("12_03_walk.bvh");
  if (!fs::exists(path)) return;
  const std::string real = ReadText(path);
  const std::string half = real.substr(0, real.size() / 2);
  const int cut_line = static_cast<int>(std::count(half.begin(), half.end(), '\n')) + 1;
  ExpectErrorAtLine(half, cut_line,
                    "numbers, expected " + std::to_string(ReadBvh(path).NumChannels()));
}

TEST(BvhTest, UpAxisOfAZUpSkeleton) {
  const std::string text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Yrotation Xrotation\n JOINT LeftFoot\n {\n  OFFSET 0.1 0 -0.9\n  CHANNELS 3 Zrotation "
      "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 0.1 -0.05\n  }\n }\n JOINT Head\n {\n  "
      "OFFSET 0 0 0.7\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 "
      "0 0.2\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0 0 0 0\n";
  TempFolder folder("bvh");
  WriteText(folder / "zup.bvh", text);
  const BvhMotion motion = ReadBvh(folder / "zup.bvh");
  EXPECT_TRUE(BvhUpAxis(motion).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(BvhStandingHeight(motion), 0.9 + 0.05 + 0.7 + 0.2, 1e-12);
}

}  // namespace
}  // namespace scanimate::tracking
