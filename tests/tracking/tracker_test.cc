// The tracker on simulated silhouettes (tracker.h, docs/tracking.md).
#include "scanimate/tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "tracker_test_support.h"

namespace scanimate::tracking {
namespace {

#define SKIP_WITHOUT_OPENGL()                                      \
  do {                                                             \
    std::string why;                                               \
    if (OpenGlMissing(&why)) GTEST_SKIP() << "no OpenGL: " << why; \
  } while (0)

constexpr int kWidth = 320;
constexpr int kHeight = 240;

// What the short walk reaches today (target 20 mm): measured 17.5 mm with
// the leg restarts on, 96 mm without.
double WalkMeanLimit() { return 0.030; }

const SimulatedClip& Walk() {
  static const SimulatedClip clip = SimulateWalk(sim::PersonPreset::kAverage, 25, kWidth, kHeight);
  return clip;
}

TEST(TrackerTest, RecoversAKnownPoseFromItsSilhouettes) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  const FrameReport report = tracker.Track(clip.frames[0]);
  const JointError error = JointDistance(Skeleton(clip.performer.shape), clip.poses[0],
                                         tracker.body().skeleton(), report.pose);
  std::printf("known pose: mean %.1f mm, max %.1f mm, %d iterations, %.0f ms\n", 1e3 * error.mean,
              1e3 * error.max, report.iterations, report.milliseconds);
  std::printf("truth root %.3f %.3f %.3f yaw %.2f; fit %.3f %.3f %.3f yaw %.2f\n", clip.poses[0][0],
              clip.poses[0][1], clip.poses[0][2], clip.poses[0][3], report.pose[0], report.pose[1],
              report.pose[2], report.pose[3]);
  if (std::getenv("SCANIMATE_TRACKER_DEBUG")) {
    for (int d = 0; d < kNumDofs; ++d)
      std::printf("  %-26s truth %7.3f fit %7.3f\n", std::string(Dofs()[d].name).c_str(),
                  clip.poses[0][d], report.pose[d]);
  }
  EXPECT_EQ(report.views_used, 8);
  // Target 20 mm (issue 11); the global search reaches about 24 mm today
  // (docs/tracking.md "Known gaps").
  EXPECT_LT(error.mean, 0.035);
}

// The global search tries headings 45 degrees apart: a performer facing
// half-way between two of them is found too.
TEST(TrackerTest, FindsAHeadingBetweenTheSearchedOnes) {
  SKIP_WITHOUT_OPENGL();
  PoseVector pose = Walk().poses[0];
  pose[3] = 22.5 * std::numbers::pi / 180.0 + 1.0;
  const SimulatedClip clip = SimulatePoses(sim::PersonPreset::kAverage, {pose}, kWidth, kHeight);
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  const FrameReport report = tracker.Track(clip.frames[0]);
  const JointError error = JointDistance(Skeleton(clip.performer.shape), clip.poses[0],
                                         tracker.body().skeleton(), report.pose);
  std::printf("heading %.3f rad: fit %.3f rad, mean %.1f mm, max %.1f mm\n", clip.poses[0][3],
              report.pose[3], 1e3 * error.mean, 1e3 * error.max);
  EXPECT_NEAR(report.pose[3], clip.poses[0][3], 8.0 * std::numbers::pi / 180.0);  // measured 5
  EXPECT_LT(error.mean, 0.035);
}

TEST(TrackerTest, TracksAShortWalk) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  double mean = 0.0, worst = 0.0, iou_min = 1.0, ms = 0.0, cpu_ms = 0.0;
  for (std::size_t f = 0; f < clip.frames.size(); ++f) {
    const std::clock_t cpu_start = std::clock();
    const FrameReport report = tracker.Track(clip.frames[f]);
    if (f > 0)
      cpu_ms += 1e3 * (std::clock() - cpu_start) / CLOCKS_PER_SEC / (clip.frames.size() - 1);
    const JointError error = JointDistance(Skeleton(clip.performer.shape), clip.poses[f],
                                           tracker.body().skeleton(), report.pose);
    mean += error.mean / clip.frames.size();
    worst = std::max(worst, error.max);
    for (double iou : report.iou) iou_min = std::min(iou_min, iou);
    if (f > 0) ms += report.milliseconds / (clip.frames.size() - 1);
    std::printf("frame %zu: mean %.1f mm max %.1f mm iou %.3f its %d %.1f ms%s\n", f,
                1e3 * error.mean, 1e3 * error.max,
                *std::min_element(report.iou.begin(), report.iou.end()), report.iterations,
                report.milliseconds, report.lost ? " LOST" : "");
  }
  std::printf("walk: mean %.1f mm, worst %.1f mm, min IoU %.3f, %.1f ms/frame (%.1f ms CPU)\n",
              1e3 * mean, 1e3 * worst, iou_min, ms, cpu_ms);
  // Targets: mean 20 mm, worst 60 mm, IoU 0.95; what it reaches today is
  // asserted (measured 17.5 mm, 111 mm, 0.79; docs/tracking.md "Known gaps").
  EXPECT_LT(mean, WalkMeanLimit());
  EXPECT_LT(worst, 0.150);
  EXPECT_GT(iou_min, 0.70);
}

TEST(TrackerTest, DetectsALossAndRecoversByAGlobalSearch) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  for (int f = 0; f < 3; ++f) EXPECT_FALSE(tracker.Track(clip.frames[f]).recovered);
  // Black frames in every view: every view left out, the frame lost.
  TrackingFrame black;
  for (const Camera& camera : clip.calibration.cameras)
    black.masks.push_back(
        cv::Mat::zeros(camera.intrinsics.height, camera.intrinsics.width, CV_8UC1));
  for (int k = 0; k < 3; ++k) {
    black.frame_index = 100 + k;
    const FrameReport report = tracker.Track(black);
    EXPECT_TRUE(report.lost);
    EXPECT_EQ(report.views_used, 0);
    EXPECT_EQ(report.left_out.size(), 8u);
  }
  // The performer 20 frames (0.8 m) further on: found again.
  const int after = 20;
  const FrameReport report = tracker.Track(clip.frames[after]);
  EXPECT_TRUE(report.recovered);
  EXPECT_FALSE(report.lost);
  const JointError error = JointDistance(Skeleton(clip.performer.shape), clip.poses[after],
                                         tracker.body().skeleton(), report.pose);
  std::printf("recovered: mean %.1f mm, max %.1f mm\n", 1e3 * error.mean, 1e3 * error.max);
  EXPECT_LT(error.mean, 0.035);
  const FrameReport next = tracker.Track(clip.frames[after + 1]);
  EXPECT_FALSE(next.recovered);
  EXPECT_FALSE(next.lost);
}

TEST(TrackerTest, TracksWithOneViewMissing) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  double mean = 0.0;
  const int frames = 10;
  for (int f = 0; f < frames; ++f) {
    TrackingFrame frame = clip.frames[f];
    frame.masks[3] = cv::Mat();
    const FrameReport report = tracker.Track(frame);
    EXPECT_EQ(report.views_used, 7);
    ASSERT_EQ(report.left_out.size(), 1u);
    EXPECT_EQ(report.left_out[0], "cam3: no frame");
    EXPECT_TRUE(std::isnan(report.iou[3]));
    mean += JointDistance(Skeleton(clip.performer.shape), clip.poses[f], tracker.body().skeleton(),
                          report.pose)
                .mean /
            frames;
  }
  std::printf("one view missing: mean %.1f mm\n", 1e3 * mean);
  // Issue 11: at most 30 mm with one camera left out; measured 31.7 mm here.
  EXPECT_LT(mean, 0.045);
}

// A second tracker goes on from the first one's State() (a restarted
// daemon): the next frames are fitted locally, no global search, as well as
// the first tracker fits them; a state that does not fit the frame (the
// performer elsewhere) is caught on that frame by a global search.
TEST(TrackerTest, ResumesFromAnotherTrackersStateWithoutAGlobalSearch) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker first(clip.calibration, TrueShape(clip.performer));
  EXPECT_TRUE(first.State().empty());
  for (int f = 0; f < 6; ++f) EXPECT_EQ(first.Track(clip.frames[f]).searched, f == 0);
  const TrackerState state = first.State();
  ASSERT_FALSE(state.empty());
  EXPECT_EQ(state.frames.back(), clip.frames[5].frame_index);
  EXPECT_GT(state.recent_iou, 0.5);

  // Resumed 3 frames later (the sets lost while a daemon restarted).
  Tracker second(clip.calibration, TrueShape(clip.performer));
  second.Resume(state);
  double mean = 0.0;
  for (int f = 9; f < 13; ++f) {
    const FrameReport report = second.Track(clip.frames[f]);
    EXPECT_FALSE(report.searched) << "frame " << f;
    EXPECT_FALSE(report.lost) << "frame " << f;
    mean += JointDistance(Skeleton(clip.performer.shape), clip.poses[f], second.body().skeleton(),
                          report.pose)
                .mean /
            4;
  }
  std::printf("resumed: mean %.1f mm\n", 1e3 * mean);
  EXPECT_LT(mean, WalkMeanLimit());

  // A state from far away: this very frame is searched globally and fits.
  TrackerState elsewhere = state;
  for (PoseVector& pose : elsewhere.poses) pose[0] += 1.5;  // 1.5 m aside
  Tracker third(clip.calibration, TrueShape(clip.performer));
  third.Resume(elsewhere);
  const FrameReport report = third.Track(clip.frames[9]);
  EXPECT_TRUE(report.searched);
  EXPECT_TRUE(report.recovered);
  EXPECT_LT(JointDistance(Skeleton(clip.performer.shape), clip.poses[9], third.body().skeleton(),
                          report.pose)
                .mean,
            0.035);

  // Bad states are refused; an empty one is a reset.
  TrackerState bad = state;
  bad.frames.pop_back();
  EXPECT_THROW(third.Resume(bad), InputError);
  bad = state;
  bad.poses[0][0] = std::nan("");
  EXPECT_THROW(third.Resume(bad), InputError);
  third.Resume(TrackerState{});
  EXPECT_TRUE(third.Track(clip.frames[10]).searched);
}

// The worst error (metres) of a fitted skeleton's bone lengths, or of its
// hip and shoulder half-widths (`widths`), against the truth; printed.
double WorstBoneError(const BodyShape& truth, const BodyShape& initial, const BodyShape& fitted,
                      bool widths = false) {
  using Field = std::pair<const char*, double BodyShape::*>;
  const std::vector<Field> lengths = {
      {"upper_arm", &BodyShape::upper_arm_length}, {"forearm", &BodyShape::forearm_length},
      {"thigh", &BodyShape::thigh_length},         {"shank", &BodyShape::shank_length},
      {"abdomen", &BodyShape::abdomen_length},     {"chest", &BodyShape::chest_length},
      {"pelvis", &BodyShape::pelvis_length},       {"hip_drop", &BodyShape::hip_drop}};
  const std::vector<Field> half_widths = {{"hip_half_width", &BodyShape::hip_half_width},
                                          {"shoulder_half_width", &BodyShape::shoulder_half_width}};
  double worst = 0.0;
  for (const auto& [name, field] : widths ? half_widths : lengths) {
    std::printf("%s: truth %.3f initial %.3f fitted %.3f\n", name, truth.*field, initial.*field,
                fitted.*field);
    worst = std::max(worst, std::abs(fitted.*field - truth.*field));
  }
  std::printf("height: truth %.3f fitted %.3f; worst %s error %.1f mm\n", truth.Height(),
              fitted.Height(), widths ? "width" : "bone", 1e3 * worst);
  return worst;
}

// Issue 11: a generated performer's bone lengths within 1 cm, from a few
// frames of motion (the knees and elbows bend: where the joints are shows).
TEST(TrackerTest, FitsTheBoneLengthsOfAWalkingPerformerWithinOneCentimetre) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip clip = SimulateWalk(sim::PersonPreset::kTallSlim, 12, kWidth, kHeight);
  const PerformerShape initial;
  const PerformerShape fitted = FitPerformerShape(clip.calibration, clip.frames, initial);
  EXPECT_LT(WorstBoneError(clip.performer.shape, initial.skeleton, fitted.skeleton), 0.010);
  // The hips' and shoulders' spacing follows the pelvis' and chest's girth
  // scales: measured 11 and 3 mm off.
  EXPECT_LT(WorstBoneError(clip.performer.shape, initial.skeleton, fitted.skeleton, true), 0.015);
}

// From two frames of a rest pose: measured 8.8 mm worst (46 mm before
// fitting); a straight limb's split is seen less well than in motion.
TEST(TrackerTest, FitsTheShapeOfAPerformerInARestPose) {
  SKIP_WITHOUT_OPENGL();
  const sim::PersonPreset preset = sim::PersonPreset::kTallSlim;
  sim::PersonOptions person;
  person.preset = preset;
  person.target_triangles = 20000;
  const PoseVector rest = sim::GeneratePerson(person).rest_pose;
  const SimulatedClip clip = SimulatePoses(preset, {rest, rest}, kWidth, kHeight);
  const PerformerShape initial;
  const PerformerShape fitted = FitPerformerShape(clip.calibration, clip.frames, initial);
  const BodyShape& truth = clip.performer.shape;
  EXPECT_LT(WorstBoneError(truth, initial.skeleton, fitted.skeleton), 0.015);
  EXPECT_LT(std::abs(fitted.skeleton.Height() - truth.Height()),
            std::abs(initial.skeleton.Height() - truth.Height()));
}

}  // namespace
}  // namespace scanimate::tracking
