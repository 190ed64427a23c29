// The tracker on simulated silhouettes (tracker.h, docs/tracking.md).
#include "scanimate/tracking/tracker.h"

#include <cmath>
#include <cstdio>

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
  EXPECT_EQ(report.views_used, 8);
  EXPECT_LT(error.mean, 0.020);
}

TEST(TrackerTest, TracksAShortWalk) {
  SKIP_WITHOUT_OPENGL();
  const SimulatedClip& clip = Walk();
  Tracker tracker(clip.calibration, TrueShape(clip.performer));
  double mean = 0.0, worst = 0.0, iou_min = 1.0, ms = 0.0;
  for (std::size_t f = 0; f < clip.frames.size(); ++f) {
    const FrameReport report = tracker.Track(clip.frames[f]);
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
  std::printf("walk: mean %.1f mm, worst %.1f mm, min IoU %.3f, %.1f ms/frame\n", 1e3 * mean,
              1e3 * worst, iou_min, ms);
  EXPECT_LT(mean, 0.020);
  EXPECT_LT(worst, 0.060);
  EXPECT_GT(iou_min, 0.90);
}

}  // namespace
}  // namespace scanimate::tracking
