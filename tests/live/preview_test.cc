// The live run's pictures (live/preview.h) on a small simulated session (2
// cameras, 320x240, a few frames): the ground-truth posed template drawn over
// the camera image where the performer is, the same body rendered as the
// "scan" from the same view, the video's frames and the contact sheet.
// Needs an EGL display (skips without one); the video needs FFmpeg.
#include "scanimate/live/preview.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "scanimate/core/image_codec.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/session.h"
#include "scanimate/core/video_writer.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/studio.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::live {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::TempFolder;
using ::testing::HasSubstr;

constexpr int kFrames = 5;
constexpr int kWidth = 320, kHeight = 240;
constexpr int kLabelRows = 24;  // the panels' labels sit above this row

fs::path SessionPath(const std::string& name) {
  return fs::temp_directory_path() /
         ("scanimate_preview_" + name + "_" + std::to_string(::getpid()));
}

// A small simulated session with ground truth, written once per binary.
fs::path WriteSession(const std::string& name, int cameras, int frames, bool bayer) {
  const fs::path path = SessionPath(name);
  fs::remove_all(path);
  sim::PersonOptions person;
  person.target_triangles = 20000;
  sim::WalkOptions walk;
  walk.duration_s = 2;
  sim::SimulationOptions options;
  options.rig.num_cameras = cameras;
  options.rig.width = kWidth;
  options.rig.height = kHeight;
  options.num_frames = frames;
  options.studio.bayer = bayer;
  sim::StudioSimulation simulation(sim::GeneratePerson(person), sim::GenerateWalk(walk), options);
  sim::WriteSimulatedSession(simulation, path);
  return path;
}

const fs::path& Session() {
  static const fs::path path = WriteSession("bgr", 2, kFrames, false);
  return path;
}

const fs::path& BayerSession() {
  static const fs::path path = WriteSession("bayer", 1, 2, true);
  return path;
}

struct SessionCleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(SessionPath("bgr"), ignored);
    fs::remove_all(SessionPath("bayer"), ignored);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new SessionCleanup);

// The session's ground truth: the template (triangles, reference) and its
// pose per rig frame.
struct GroundTruthTemplate {
  Mesh reference;
  PointCache poses;
  explicit GroundTruthTemplate(const SessionReader& session)
      : reference(ReadMesh(session.GroundTruthPath("template_reference.obj"))),
        poses(ReadPc2(session.GroundTruthPath("template_poses.pc2"))) {}
};

std::vector<cv::Mat> ReadVideo(const fs::path& file) {
  cv::VideoCapture capture(file.string(), cv::CAP_FFMPEG);
  std::vector<cv::Mat> frames;
  for (cv::Mat frame; capture.isOpened() && capture.read(frame);) frames.push_back(frame.clone());
  return frames;
}

// The fraction of `region`'s pixels (CV_8UC1, non-zero) where `test` holds.
template <typename Test>
double FractionWhere(const cv::Mat& region, Test test) {
  int inside = 0, holds = 0;
  for (int y = kLabelRows; y < region.rows; ++y)
    for (int x = 0; x < region.cols; ++x) {
      if (!region.at<uchar>(y, x)) continue;
      ++inside;
      holds += test(y, x);
    }
  return inside ? static_cast<double>(holds) / inside : 0;
}

int MaxChannelDifference(const cv::Vec3b& a, const cv::Vec3b& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

// The performer's ground-truth silhouette, shrunk (inside) and grown then
// inverted (well away from the body).
cv::Mat Inside(const cv::Mat& mask, int pixels) {
  cv::Mat out;
  cv::erode(mask, out,
            cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * pixels + 1, 2 * pixels + 1}));
  return out;
}
cv::Mat FarOutside(const cv::Mat& mask, int pixels) {
  cv::Mat grown;
  cv::dilate(mask, grown,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * pixels + 1, 2 * pixels + 1}));
  return grown == 0;
}

class PreviewTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no headless OpenGL: " << why;
  }
};

TEST_F(PreviewTest, DrawsTheTemplateOverTheBodyAndRendersTheScanFromTheSameView) {
  const SessionReader session(Session());
  const GroundTruthTemplate truth(session);
  ASSERT_EQ(truth.poses.frames.size(), static_cast<std::size_t>(kFrames));
  TempFolder temp("preview");
  PreviewOptions options;
  options.camera = 1;
  options.panel_height = kHeight;  // the camera's own size: the left panel is its frame
  if (VideoWriterAvailable()) options.video = temp / "preview.mp4";
  options.contact_sheet = temp / "sheet.png";
  options.sheet_frames = 4;
  options.expected_frames = kFrames;
  PreviewWriter preview(session, truth.reference.F, truth.reference.F, truth.reference.V, options);
  EXPECT_TRUE(preview.last_frame().empty());

  std::vector<cv::Mat> composites;
  for (int k = 0; k < kFrames; ++k) {
    preview.Add(k, truth.poses.frames[k], truth.poses.frames[k]);
    const cv::Mat& frame = preview.last_frame();
    ASSERT_EQ(frame.size(), cv::Size(2 * kWidth, kHeight));
    ASSERT_EQ(frame.type(), CV_8UC3);
    composites.push_back(frame.clone());

    const cv::Mat left = frame(cv::Rect(0, 0, kWidth, kHeight));
    const cv::Mat right = frame(cv::Rect(kWidth, 0, kWidth, kHeight));
    const cv::Mat raw = session.ReadFrame(1, static_cast<std::size_t>(session.FindFrame(1, k)));
    const cv::Mat mask = session.ReadGroundTruthMask(1, k);
    cv::Mat tinted;
    cv::addWeighted(raw, 1 - options.overlay_opacity,
                    cv::Mat(raw.size(), CV_8UC3, options.overlay_colour), options.overlay_opacity,
                    0, tinted);
    // Left: tinted where the performer is, the camera's pixels exactly well
    // away from it. (The template is not the performer's exact shape.)
    const double overlaid = FractionWhere(Inside(mask, 3), [&](int y, int x) {
      return MaxChannelDifference(left.at<cv::Vec3b>(y, x), tinted.at<cv::Vec3b>(y, x)) <= 2;
    });
    const double untouched = FractionWhere(FarOutside(mask, 20), [&](int y, int x) {
      return left.at<cv::Vec3b>(y, x) == raw.at<cv::Vec3b>(y, x);
    });
    EXPECT_GT(overlaid, 0.8) << "frame " << k;
    EXPECT_GT(untouched, 0.99) << "frame " << k;
    // Right: the body differs from the empty studio, the studio around it
    // matches the session's background plate (the same view; the plate has
    // sensor noise, the preview none, and the body casts a shadow).
    const cv::Mat background = session.ReadBackground(1);
    const double body = FractionWhere(Inside(mask, 3), [&](int y, int x) {
      return MaxChannelDifference(right.at<cv::Vec3b>(y, x), background.at<cv::Vec3b>(y, x)) > 20;
    });
    const double studio = FractionWhere(FarOutside(mask, 20), [&](int y, int x) {
      return MaxChannelDifference(right.at<cv::Vec3b>(y, x), background.at<cv::Vec3b>(y, x)) <= 10;
    });
    EXPECT_GT(body, 0.8) << "frame " << k;
    EXPECT_GT(studio, 0.9) << "frame " << k;
  }

  const PreviewSummary summary = preview.Finish();
  EXPECT_EQ(summary.frames, kFrames);
  EXPECT_EQ(summary.sheet_frames, 4);
  // Two columns, two rows, 4-pixel gaps; the first and the last picture of
  // the run are on it, exactly (PNG).
  const cv::Mat sheet = ReadImageFile(options.contact_sheet, ImageColour::kBgr);
  ASSERT_EQ(sheet.size(), cv::Size(2 * 2 * kWidth + 3 * 4, 2 * kHeight + 3 * 4));
  EXPECT_EQ(cv::norm(sheet(cv::Rect(4, 4, 2 * kWidth, kHeight)), composites.front(), cv::NORM_INF),
            0);
  EXPECT_EQ(cv::norm(sheet(cv::Rect(8 + 2 * kWidth, 8 + kHeight, 2 * kWidth, kHeight)),
                     composites.back(), cv::NORM_INF),
            0);
  for (const fs::directory_entry& entry : fs::directory_iterator(temp.path()))
    EXPECT_EQ(entry.path().filename().string().rfind(".sheet", 0), std::string::npos)
        << "a staged sheet was left: " << entry.path();
  if (const char* keep = std::getenv("SCANIMATE_KEEP_PREVIEW_SHEET"))
    fs::copy_file(options.contact_sheet, keep, fs::copy_options::overwrite_existing);

  if (options.video.empty()) return;
  EXPECT_FALSE(summary.codec.empty());
  const std::vector<cv::Mat> video = ReadVideo(options.video);
  ASSERT_EQ(video.size(), static_cast<std::size_t>(kFrames)) << summary.codec;
  for (int k = 0; k < kFrames; ++k) {
    ASSERT_EQ(video[k].size(), cv::Size(2 * kWidth, kHeight));
    EXPECT_GT(cv::PSNR(video[k], composites[k]), 30.0) << summary.codec << " frame " << k;
  }
  EXPECT_EQ(preview.Finish().frames, kFrames) << "again: the same summary";
}

TEST_F(PreviewTest, ScalesToThePanelHeightAndShowsADroppedFrameAsGrey) {
  const SessionReader session(Session());
  const GroundTruthTemplate truth(session);
  PreviewOptions options;
  options.panel_height = 120;  // half the camera's size
  PreviewWriter preview(session, truth.reference.F, truth.reference.F, truth.reference.V, options);
  preview.Add(2, truth.poses.frames[2], truth.poses.frames[2]);
  ASSERT_EQ(preview.last_frame().size(), cv::Size(2 * 160, 120));
  // The template drawn at half size where the performer is: the camera's
  // frame scaled as the preview does, tinted.
  const cv::Mat left = preview.last_frame()(cv::Rect(0, 0, 160, 120));
  cv::Mat raw, mask, tinted;
  cv::resize(session.ReadFrame(0, static_cast<std::size_t>(session.FindFrame(0, 2))), raw,
             left.size(), 0, 0, cv::INTER_AREA);
  cv::resize(session.ReadGroundTruthMask(0, 2), mask, left.size(), 0, 0, cv::INTER_NEAREST);
  cv::addWeighted(raw, 1 - options.overlay_opacity,
                  cv::Mat(raw.size(), CV_8UC3, options.overlay_colour), options.overlay_opacity, 0,
                  tinted);
  EXPECT_GT(FractionWhere(Inside(mask, 2),
                          [&](int y, int x) {
                            return MaxChannelDifference(left.at<cv::Vec3b>(y, x),
                                                        tinted.at<cv::Vec3b>(y, x)) <= 2;
                          }),
            0.8);
  EXPECT_GT(FractionWhere(
                FarOutside(mask, 10),
                [&](int y, int x) { return left.at<cv::Vec3b>(y, x) == raw.at<cv::Vec3b>(y, x); }),
            0.99);

  // A frame the session does not have: grey under the template.
  preview.Add(kFrames + 10, truth.poses.frames[4], truth.poses.frames[4]);
  EXPECT_EQ(preview.last_frame().at<cv::Vec3b>(119, 0), cv::Vec3b(64, 64, 64));
  EXPECT_THROW(preview.Add(3, truth.poses.frames[3], truth.poses.frames[3]), std::invalid_argument);
  EXPECT_THAT(InputErrorOf([&] {
                preview.Add(kFrames + 11, truth.poses.frames[4].topRows(10), truth.poses.frames[4]);
              }),
              HasSubstr("the template has 10 vertices"));
  EXPECT_EQ(preview.Finish().frames, 2);
  EXPECT_THROW(preview.Add(kFrames + 12, truth.poses.frames[4], truth.poses.frames[4]),
               std::logic_error);
}

TEST_F(PreviewTest, DebayersABayerSession) {
  const SessionReader session(BayerSession());
  ASSERT_EQ(session.info().pixel_format, PixelFormat::kBayerBggr8);
  const GroundTruthTemplate truth(session);
  PreviewOptions options;
  options.panel_height = kHeight;
  options.overlay_opacity = 0;  // the camera's pixels everywhere but the outline
  PreviewWriter preview(session, truth.reference.F, truth.reference.F, truth.reference.V, options);
  preview.Add(1, truth.poses.frames[1], truth.poses.frames[1]);
  cv::Mat expected;
  cv::cvtColor(session.ReadFrame(0, 1), expected, cv::COLOR_BayerRG2BGR);
  const cv::Mat left = preview.last_frame()(cv::Rect(0, 0, kWidth, kHeight));
  const double same = FractionWhere(
      cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(255)),
      [&](int y, int x) { return left.at<cv::Vec3b>(y, x) == expected.at<cv::Vec3b>(y, x); });
  EXPECT_GT(same, 0.9);
}

TEST_F(PreviewTest, RefusesBadOptionsAndMeshes) {
  const SessionReader session(Session());
  const GroundTruthTemplate truth(session);
  const Triangles& F = truth.reference.F;
  const Vertices& V = truth.reference.V;
  auto refusal = [&](const PreviewOptions& options) {
    return InputErrorOf([&] { PreviewWriter(session, F, F, V, options); });
  };
  PreviewOptions options;
  options.camera = 2;
  EXPECT_THAT(refusal(options), HasSubstr("camera 2: the session"));
  options = {};
  options.panel_height = 0;
  EXPECT_THAT(refusal(options), HasSubstr("panel_height"));
  options = {};
  options.contact_sheet = "sheet.png";
  EXPECT_THAT(refusal(options), HasSubstr("expected_frames"));
  options = {};
  options.video = "preview.avi";
  EXPECT_THAT(refusal(options), HasSubstr("preview.avi"));
  options = {};
  options.overlay_opacity = 1.5;
  EXPECT_THAT(refusal(options), HasSubstr("overlay_opacity"));
  EXPECT_THAT(InputErrorOf([&] { PreviewWriter(session, F, F, V.topRows(10), PreviewOptions{}); }),
              HasSubstr("the scan's triangles index vertex"));
}

}  // namespace
}  // namespace scanimate::live
