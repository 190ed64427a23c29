// Silhouette extraction against the simulated studio's ground truth: sensor
// noise, soft shadows, exposure flicker and a lighting change.
#include "scanimate/acquisition/silhouette.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "scanimate/core/error.h"
#include "scanimate/sim/studio.h"

namespace scanimate::acquisition {
namespace {

#define SKIP_WITHOUT_OPENGL()                                                      \
  do {                                                                             \
    std::string why;                                                               \
    if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why; \
  } while (0)

const sim::Person& SmallPerformer() {
  static const sim::Person person = [] {
    sim::PersonOptions options;
    options.target_triangles = 20000;
    return sim::GeneratePerson(options);
  }();
  return person;
}

const tracking::MotionClip& Walk() {
  static const tracking::MotionClip walk = [] {
    sim::WalkOptions options;
    options.duration_s = 4.0;
    options.shape = SmallPerformer().shape;
    return sim::GenerateWalk(options);
  }();
  return walk;
}

// Default noise and shadows, flicker +-15 %, the light dropping to 60 % from
// frame 20 on. The IoU bound is for 640x480: at 320x240 the one-pixel
// uncertainty of the outline alone costs about 2 % of IoU.
sim::SimulationOptions Faulty(bool bayer = false, int width = 640, int height = 480) {
  sim::SimulationOptions options;
  options.rig.width = width;
  options.rig.height = height;
  options.studio.bayer = bayer;
  options.faults.flicker_amplitude = 0.15;
  options.faults.lighting_change_frame = 20;
  return options;
}

struct Quality {
  std::vector<double> view_mean;  // per camera
  double frame_min = 1;           // worst single view frame
};

// Extracts every view of frames 0, step, ... up to 40 (before and after the
// lighting change) and compares with the ground truth.
Quality Measure(const sim::SimulationOptions& sim_options, SilhouetteOptions options,
                int step = 8) {
  sim::StudioSimulation simulation(SmallPerformer(), Walk(), sim_options);
  const std::vector<cv::Mat> plates = simulation.RenderBackgrounds();
  options.pixel_format = sim_options.studio.bayer ? PixelFormat::kBayerBggr8 : PixelFormat::kBgr8;
  std::vector<SilhouetteExtractor> extractors;
  for (const cv::Mat& plate : plates) extractors.emplace_back(plate, options);
  Quality quality;
  quality.view_mean.assign(plates.size(), 0.0);
  std::vector<int> counts(plates.size(), 0);
  sim::SimulatedFrameSet set;
  cv::Mat mask;
  for (int frame = 0; frame <= 40; frame += step) {
    simulation.RenderFrameSet(frame, &set);
    for (std::size_t c = 0; c < plates.size(); ++c) {
      EXPECT_TRUE(extractors[c].Extract(set.cameras[c].image, &mask));
      EXPECT_EQ(mask.type(), CV_8UC1);
      const double iou = MaskIoU(mask, set.cameras[c].silhouette);
      quality.view_mean[c] += iou;
      ++counts[c];
      quality.frame_min = std::min(quality.frame_min, iou);
    }
  }
  for (std::size_t c = 0; c < plates.size(); ++c) quality.view_mean[c] /= counts[c];
  return quality;
}

void Report(const char* what, const Quality& quality) {
  std::printf("%s: mean IoU per view", what);
  for (double iou : quality.view_mean) std::printf(" %.4f", iou);
  std::printf("; worst frame %.4f\n", quality.frame_min);
}

TEST(SilhouetteTest, OptionsAreValidatedWithAReason) {
  SilhouetteOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.brightness_lower = 1.5;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("brightness_lower"), std::string::npos);
  options = SilhouetteOptions{};
  options.open_kernel = 4;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("open_kernel"), std::string::npos);
  EXPECT_THROW(SilhouetteExtractor(cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(100)), options),
               std::invalid_argument);
}

TEST(SilhouetteTest, MismatchedFramesAreInputErrors) {
  const cv::Mat plate(40, 60, CV_8UC3, cv::Scalar(90, 120, 150));
  SilhouetteExtractor extractor(plate, SilhouetteOptions{});
  cv::Mat mask;
  EXPECT_THROW(extractor.Extract(cv::Mat(40, 61, CV_8UC3), &mask), InputError);
  EXPECT_THROW(extractor.Extract(cv::Mat(40, 60, CV_8UC1), &mask), InputError);
  EXPECT_THROW(SilhouetteExtractor(cv::Mat(), SilhouetteOptions{}), InputError);
}

TEST(SilhouetteTest, SyntheticSquareUnderGainAndShadowIsFound) {
  // A grey-green studio, a red square "performer" and a dark shadow band of
  // the studio's colour, the whole frame 30 % darker (lighting change).
  cv::Mat plate(120, 160, CV_8UC3, cv::Scalar(100, 140, 120));
  cv::Mat frame = plate.clone();
  frame(cv::Rect(10, 80, 140, 20)) = cv::Scalar(45, 63, 54);  // shadow: 0.45 x plate
  frame(cv::Rect(60, 30, 40, 50)) = cv::Scalar(40, 40, 200);  // performer
  frame.convertTo(frame, -1, 0.7);
  SilhouetteExtractor extractor(plate, SilhouetteOptions{});
  cv::Mat mask, truth = cv::Mat::zeros(plate.size(), CV_8UC1);
  truth(cv::Rect(60, 30, 40, 50)) = 255;
  SilhouetteStats stats;
  ASSERT_TRUE(extractor.Extract(frame, &mask, &stats));
  EXPECT_NEAR(stats.gain, 0.7, 0.02);
  EXPECT_GT(MaskIoU(mask, truth), 0.99);
  EXPECT_EQ(stats.components_kept, 1);

  // Without gain compensation the darker frame floods the mask.
  SilhouetteOptions fixed;
  fixed.gain_compensation = false;
  fixed.brightness_lower = 0.8;
  SilhouetteExtractor uncompensated(plate, fixed);
  uncompensated.Extract(frame, &mask);
  EXPECT_LT(MaskIoU(mask, truth), 0.5);

  // A black frame (lens cap) is reported, with an empty mask.
  EXPECT_FALSE(extractor.Extract(cv::Mat::zeros(plate.size(), CV_8UC3), &mask, &stats));
  EXPECT_EQ(cv::countNonZero(mask), 0);
}

TEST(SilhouetteTest, SmallBlobsAreDroppedAndSmallHolesFilled) {
  const cv::Mat plate(200, 200, CV_8UC3, cv::Scalar(100, 140, 120));
  cv::Mat frame = plate.clone();
  frame(cv::Rect(50, 50, 80, 100)) = cv::Scalar(40, 40, 200);
  frame(cv::Rect(80, 90, 4, 4)) = plate.at<cv::Vec3b>(0, 0);  // 16-pixel hole
  frame(cv::Rect(170, 10, 3, 3)) = cv::Scalar(40, 40, 200);   // 9-pixel speck
  SilhouetteOptions options;
  options.median_kernel = 0;
  options.open_kernel = 0;
  options.close_kernel = 0;
  SilhouetteExtractor extractor(plate, options);
  cv::Mat mask;
  SilhouetteStats stats;
  extractor.Extract(frame, &mask, &stats);
  EXPECT_EQ(stats.components_kept, 1);
  EXPECT_EQ(stats.components_dropped, 1);
  EXPECT_EQ(stats.holes_filled, 1);
  EXPECT_EQ(mask.at<uchar>(91, 81), 255);
  EXPECT_EQ(mask.at<uchar>(11, 171), 0);
  EXPECT_EQ(cv::countNonZero(mask), 80 * 100);
}

// The clean-up's special cases: a lone small blob, a ring whose only
// background inside is a hole, and a speck inside the box of a U whose
// pixels must not be touched when the speck is cleared.
TEST(SilhouetteTest, ComponentCleanUpHandlesLoneBlobsRingsAndSpecksInsideOtherBoxes) {
  const cv::Mat plate(200, 200, CV_8UC3, cv::Scalar(100, 140, 120));
  const cv::Scalar red(40, 40, 200);
  SilhouetteOptions options;
  options.median_kernel = 0;
  options.open_kernel = 0;
  options.close_kernel = 0;
  options.refine_edges = false;
  SilhouetteExtractor extractor(plate, options);
  cv::Mat mask;
  SilhouetteStats stats;

  cv::Mat lone = plate.clone();
  lone(cv::Rect(30, 30, 3, 3)) = red;
  extractor.Extract(lone, &mask, &stats);
  EXPECT_EQ(stats.components_dropped, 1);
  EXPECT_EQ(stats.components_kept, 0);
  EXPECT_EQ(cv::countNonZero(mask), 0);

  cv::Mat ring = plate.clone();
  ring(cv::Rect(40, 40, 60, 60)) = red;
  ring(cv::Rect(60, 60, 4, 4)) = plate.at<cv::Vec3b>(0, 0);  // the ring's inside
  extractor.Extract(ring, &mask, &stats);
  EXPECT_EQ(stats.components_kept, 1);
  EXPECT_EQ(stats.holes_filled, 1);
  EXPECT_EQ(cv::countNonZero(mask), 60 * 60);

  // A U open at the top (its inside touches the box: not a hole) with a
  // 4-pixel speck between its arms.
  cv::Mat u = plate.clone();
  u(cv::Rect(40, 40, 10, 100)) = red;
  u(cv::Rect(110, 40, 10, 100)) = red;
  u(cv::Rect(40, 130, 80, 10)) = red;
  u(cv::Rect(80, 80, 2, 2)) = red;
  extractor.Extract(u, &mask, &stats);
  EXPECT_EQ(stats.components_kept, 1);
  EXPECT_EQ(stats.components_dropped, 1);
  EXPECT_EQ(stats.holes_filled, 0);
  EXPECT_EQ(mask.at<uchar>(80, 80), 0);
  EXPECT_EQ(cv::countNonZero(mask), 2 * 10 * 100 + 60 * 10);
}

TEST(SilhouetteTest, UpdateBackgroundFollowsASlowChangeOfTheStudio) {
  const cv::Mat plate(60, 80, CV_8UC3, cv::Scalar(100, 140, 120));
  cv::Mat changed = plate.clone();
  changed(cv::Rect(0, 0, 20, 60)) = cv::Scalar(60, 60, 160);  // a prop moved in
  SilhouetteExtractor extractor(plate, SilhouetteOptions{});
  cv::Mat mask;
  extractor.Extract(changed, &mask);
  EXPECT_GT(cv::countNonZero(mask), 1000);
  const cv::Mat empty = cv::Mat::zeros(plate.size(), CV_8UC1);
  for (int k = 0; k < 40; ++k) extractor.UpdateBackground(changed, empty, 0.2);
  extractor.Extract(changed, &mask);
  EXPECT_EQ(cv::countNonZero(mask), 0);
}

TEST(SilhouetteTest, MeanIoUAtLeast097InEveryViewWithNoiseShadowsFlickerAndLightingChange) {
  SKIP_WITHOUT_OPENGL();
  const Quality quality = Measure(Faulty(), SilhouetteOptions{});
  Report("chromaticity", quality);
  for (std::size_t c = 0; c < quality.view_mean.size(); ++c)
    EXPECT_GE(quality.view_mean[c], 0.97) << "camera " << c;
  EXPECT_GE(quality.frame_min, 0.93);
}

TEST(SilhouetteTest, BayerInputIsDebayeredAndAsGood) {
  SKIP_WITHOUT_OPENGL();
  // Bilinear demosaicing widens the mixed outline and correlates the noise:
  // a looser bound (measured about 0.90 in the worst view; docs/silhouettes.md).
  SilhouetteOptions options;
  options.chroma_abs_threshold = 10;
  options.chroma_rel_threshold = 0.05;
  const Quality quality = Measure(Faulty(/*bayer=*/true), options, 20);
  Report("chromaticity, Bayer", quality);
  for (std::size_t c = 0; c < quality.view_mean.size(); ++c)
    EXPECT_GE(quality.view_mean[c], 0.88) << "camera " << c;
}

TEST(SilhouetteTest, TheShadowOnTheFloorStaysBackground) {
  SKIP_WITHOUT_OPENGL();
  sim::SimulationOptions sim_options = Faulty(false, 320, 240);
  sim::StudioSimulation simulation(SmallPerformer(), Walk(), sim_options);
  const std::vector<cv::Mat> plates = simulation.RenderBackgrounds();
  sim::SimulatedFrameSet set;
  simulation.RenderFrameSet(8, &set);
  int shadow_pixels = 0, shadow_marked = 0;
  for (std::size_t c = 0; c < plates.size(); ++c) {
    const cv::Mat& frame = set.cameras[c].image;
    const cv::Mat& truth = set.cameras[c].silhouette;
    // Shadow: studio pixels (away from the body) clearly darker than the
    // plate after the frame's gain.
    cv::Mat grey_frame, grey_plate, near_body;
    cv::cvtColor(frame, grey_frame, cv::COLOR_BGR2GRAY);
    cv::cvtColor(plates[c], grey_plate, cv::COLOR_BGR2GRAY);
    cv::dilate(truth, near_body, cv::Mat(), cv::Point(-1, -1), 3);
    SilhouetteExtractor extractor(plates[c], SilhouetteOptions{});
    cv::Mat mask;
    SilhouetteStats stats;
    extractor.Extract(frame, &mask, &stats);
    for (int y = 0; y < frame.rows; ++y)
      for (int x = 0; x < frame.cols; ++x) {
        if (near_body.at<uchar>(y, x)) continue;
        const double ratio = grey_frame.at<uchar>(y, x) /
                             (stats.gain * std::max<int>(grey_plate.at<uchar>(y, x), 1));
        if (ratio > 0.75 || grey_plate.at<uchar>(y, x) < 40) continue;
        ++shadow_pixels;
        shadow_marked += mask.at<uchar>(y, x) != 0;
      }
  }
  std::printf("shadow pixels %d, marked foreground %d\n", shadow_pixels, shadow_marked);
  ASSERT_GT(shadow_pixels, 200) << "the key light casts the performer's shadow on the floor";
  EXPECT_LT(shadow_marked, shadow_pixels / 50);
}

TEST(SilhouetteTest, Mog2AndKnnOptionsRunWithASaneIoU) {
  SKIP_WITHOUT_OPENGL();
  for (SilhouetteMethod method : {SilhouetteMethod::kMog2, SilhouetteMethod::kKnn}) {
    SilhouetteOptions options;
    options.method = method;
    const Quality quality = Measure(Faulty(), options, 20);
    Report(method == SilhouetteMethod::kMog2 ? "mog2" : "knn", quality);
    for (std::size_t c = 0; c < quality.view_mean.size(); ++c)
      EXPECT_GE(quality.view_mean[c], 0.93) << "camera " << c;  // measured >= 0.96
  }
}

}  // namespace
}  // namespace scanimate::acquisition
