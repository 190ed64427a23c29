// shape.json (tracker.h, docs/tracking.md) and the tracker's refusals.
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/tracking/tracker.h"
#include "testing/temp_folder.h"

namespace scanimate::tracking {
namespace {

using test_support::TempFolder;
using ::testing::HasSubstr;
using ::testing::Not;

PerformerShape SomeShape() {
  PerformerShape shape;
  shape.skeleton = BodyShape().ScaledToHeight(1.9);
  shape.skeleton.thigh_length = 0.47;
  shape.girths = SegmentGirths().ScaledGirths(0.9);
  shape.girths.bone[3].far_width = 0.09;
  return shape;
}

std::string ReadError(const std::filesystem::path& file) {
  try {
    ReadPerformerShape(file);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no error)";
}

void WriteText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

TEST(PerformerShapeTest, RoundTripsThroughShapeJson) {
  TempFolder temp("shape");
  const auto file = temp.path() / "shape.json";
  const PerformerShape shape = SomeShape();
  WritePerformerShape(file, shape);
  const PerformerShape read = ReadPerformerShape(file);
  EXPECT_DOUBLE_EQ(read.skeleton.thigh_length, 0.47);
  EXPECT_DOUBLE_EQ(read.skeleton.Height(), shape.skeleton.Height());
  for (int bone = 0; bone < kNumBones; ++bone) {
    EXPECT_DOUBLE_EQ(read.girths.bone[bone].near_width, shape.girths.bone[bone].near_width);
    EXPECT_DOUBLE_EQ(read.girths.bone[bone].far_thickness, shape.girths.bone[bone].far_thickness);
  }
  EXPECT_DOUBLE_EQ(read.girths.bone[3].far_width, 0.09);
  EXPECT_FALSE(std::filesystem::exists(temp.path() / "shape.json.tmp"));
}

TEST(PerformerShapeTest, ErrorsNameTheFileAndTheKey) {
  TempFolder temp("shape");
  const auto file = temp.path() / "shape.json";
  EXPECT_THAT(ReadError(file), HasSubstr("shape.json: cannot open"));
  WriteText(file, "{\"version\": 1, \"skeleton\": ");
  EXPECT_THAT(ReadError(file), HasSubstr("malformed JSON"));
  WriteText(file, "{\"version\": 2}");
  EXPECT_THAT(ReadError(file), HasSubstr("\"version\": expected 1"));

  WritePerformerShape(file, SomeShape());
  std::ifstream in(file);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    WriteText(file, text);
    return ReadError(file);
  };
  EXPECT_THAT(replaced("\"thigh_length\"", "\"thigh_lenght\""),
              HasSubstr("missing key \"skeleton.thigh_length\""));
  EXPECT_THAT(replaced("\"thigh_length\": 0.47", "\"thigh_length\": -0.47"),
              HasSubstr("\"skeleton.thigh_length\": must be in (0, 3) m"));
  EXPECT_THAT(replaced("\"thigh_length\": 0.47", "\"thigh_length\": \"long\""),
              HasSubstr("\"skeleton.thigh_length\": expected a number"));
  EXPECT_THAT(replaced("\"head\": [", "\"head\": [0.1, "), HasSubstr("\"girths.head\": expected"));
  EXPECT_THAT(replaced("\"head\": [", "\"heda\": ["), HasSubstr("missing key \"girths.head\""));
  for (const std::string& message : {ReadError(file)}) {
    EXPECT_THAT(message, HasSubstr(file.string()));
    EXPECT_THAT(message, Not(HasSubstr("\n")));
  }
}

TEST(TrackerInputTest, RefusesBadOptionsAndShapes) {
  Calibration calibration;
  EXPECT_THROW(Tracker(calibration, PerformerShape{}), InputError);
  calibration.cameras.resize(1);
  calibration.cameras[0].name = "cam0";
  calibration.cameras[0].intrinsics = {64, 48, 50, 50, 31.5, 23.5, {}};
  TrackerOptions options;
  options.lost_iou = 2.0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("lost_iou"));
  EXPECT_THROW(Tracker(calibration, PerformerShape{}, options), InputError);
  PerformerShape bad;
  bad.skeleton.thigh_length = -1.0;
  EXPECT_THROW(Tracker(calibration, bad), InputError);
}

TEST(TrackerInputTest, AMaskCountOrSizeOtherThanTheCalibrationsIsBadInput) {
  Calibration calibration;
  for (int i = 0; i < 2; ++i) {
    Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.intrinsics = {64, 48, 50, 50, 31.5, 23.5, {}};
    camera.translation_cam_from_world = Eigen::Vector3d(0, 0, 3);
    calibration.cameras.push_back(camera);
  }
  Tracker tracker(calibration, PerformerShape{});
  TrackingFrame frame;
  frame.frame_index = 7;
  frame.masks.assign(1, cv::Mat::zeros(48, 64, CV_8UC1));
  try {
    tracker.Track(frame);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("frame 7: 1 masks for 2 cameras"));
  }
  frame.masks.assign(2, cv::Mat::zeros(48, 64, CV_8UC1));
  frame.masks[1] = cv::Mat::zeros(40, 64, CV_8UC1);
  try {
    tracker.Track(frame);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("mask of cam1 is 64x40"));
    EXPECT_THAT(error.what(), Not(HasSubstr("\n")));
  }
  // Two empty views: nothing to fit, the frame is lost and both are named.
  frame.masks[1] = cv::Mat();
  const FrameReport report = tracker.Track(frame);
  EXPECT_EQ(report.views_used, 0);
  EXPECT_TRUE(report.lost);
  ASSERT_EQ(report.left_out.size(), 2u);
  EXPECT_EQ(report.left_out[0], "cam0: empty silhouette");
  EXPECT_EQ(report.left_out[1], "cam1: no frame");
}

}  // namespace
}  // namespace scanimate::tracking
