// Position constraints (PositionConstraints::kMarkers) and the fast method's
// timed choice of strategy.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/people.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::retarget {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

RetargetOptions Options(RetargetMethod method, PositionConstraints constraints) {
  RetargetOptions options;
  options.method = method;
  options.constraints = constraints;
  return options;
}

// Enclosed volume of a closed, consistently oriented mesh.
double Volume(const Vertices& V, const Triangles& F) {
  double six_volume = 0;
  for (int t = 0; t < F.rows(); ++t) {
    const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

// A simulated performer and its template, as `scanimate sim` writes them
// (docs/sessions.md, groundtruth/), on a short generated walk: small enough
// for CI (20 K triangles, 1 s at 25 fps).
struct WalkCase {
  sim::Person performer;
  tracking::TemplateBody template_body;
  Mesh template_reference;
  Correspondences correspondences;
  tracking::MotionClip clip;
};

const WalkCase& Walk() {
  static const WalkCase* walk = [] {
    sim::PersonOptions person;
    person.preset = sim::ParsePersonPreset("tall_slim");
    person.target_triangles = 20000;
    sim::Person performer = sim::GeneratePerson(person);
    tracking::TemplateBody body(
        performer.shape, tracking::SegmentGirths().ScaledGirths(performer.shape.Height() /
                                                                tracking::BodyShape().Height()));
    Mesh reference = body.ReferenceMesh(performer.rest_pose);
    const std::vector<int> scan_labels = sim::TriangleBones(performer);
    Correspondences c = SuggestLabelledCorrespondences(
        {&reference, &body.triangle_bone(), "template", "template labels"},
        {&performer.rest_mesh, &scan_labels, "performer", "performer labels"},
        tracking::TemplateMarkerTriangles(body.triangle_bone(), 6), "correspondences");
    sim::WalkOptions walk_options;
    walk_options.duration_s = 1.0;
    walk_options.shape = performer.shape;
    tracking::MotionClip clip = sim::GenerateWalk(walk_options);
    return new WalkCase{std::move(performer), std::move(body), std::move(reference), std::move(c),
                        std::move(clip)};
  }();
  return *walk;
}

TEST(PositionConstraints, TheTemplatesOwnSegmentsAsTargetGiveThePosedTemplate) {
  const WalkCase& walk = Walk();
  const Mesh& reference = walk.template_reference;
  Correspondences own;
  for (int t : tracking::TemplateMarkerTriangles(walk.template_body.triangle_bone(), 6))
    own.pairs.push_back({t, t, ""});
  const double diagonal = BoundingBoxDiagonal(reference.V);
  for (RetargetMethod method : {RetargetMethod::kDirect, RetargetMethod::kFast}) {
    Retargeter retargeter(reference, reference, own,
                          Options(method, PositionConstraints::kMarkers));
    for (int k = 0; k < walk.clip.NumFrames(); k += 5) {
      const Vertices posed = walk.template_body.Pose(walk.clip.poses[k]);
      const Vertices out = retargeter.Deform(posed);
      EXPECT_LT((out - posed).rowwise().norm().maxCoeff(), 1e-6 * diagonal)
          << (method == RetargetMethod::kFast ? "fast" : "direct") << ", frame " << k;
    }
  }
}

// With the paper's method too (kNone), which the comparison needs.
TEST(PositionConstraints, FastAndDirectAgreeWithAndWithout) {
  const WalkCase& walk = Walk();
  const double diagonal = BoundingBoxDiagonal(walk.performer.rest_mesh.V);
  for (PositionConstraints constraints :
       {PositionConstraints::kMarkers, PositionConstraints::kNone}) {
    Retargeter direct(walk.performer.rest_mesh, walk.template_reference, walk.correspondences,
                      Options(RetargetMethod::kDirect, constraints));
    Retargeter fast(walk.performer.rest_mesh, walk.template_reference, walk.correspondences,
                    Options(RetargetMethod::kFast, constraints));
    Vertices a, b;
    double worst = 0;
    for (int k = 0; k < walk.clip.NumFrames(); k += 2) {
      const Vertices posed = walk.template_body.Pose(walk.clip.poses[k]);
      direct.Deform(posed, &a);
      fast.Deform(posed, &b);
      worst = std::max(worst, (a - b).rowwise().norm().maxCoeff());
    }
    EXPECT_LT(worst, 1e-5 * diagonal)
        << (constraints == PositionConstraints::kNone ? "none" : "markers");
  }
}

// The performer retargeted onto its own rest body against its true posed
// body (the figures: the paper's method 50 mm mean, 117 mm at the feet).
TEST(PositionConstraints, APerformerOnItsOwnRestBodyFollowsItsTruePose) {
  const WalkCase& walk = Walk();
  const Mesh& rest = walk.performer.rest_mesh;
  RetargetOptions options = Options(RetargetMethod::kFast, PositionConstraints::kMarkers);
  options.body_scale = 1.0;  // the template is the performer's own size
  Retargeter retargeter(rest, walk.template_reference, walk.correspondences, options);
  std::vector<double> errors;
  double feet_sum = 0, worst_volume_change = 0, truth_volume_change = 0;
  int feet_count = 0;
  const double rest_volume = Volume(rest.V, rest.F);
  Vertices out;
  for (const auto& pose : walk.clip.poses) {
    retargeter.Deform(walk.template_body.Pose(pose), &out);
    const Vertices truth = sim::PosePerson(walk.performer, pose);
    for (int v = 0; v < rest.V.rows(); ++v) {
      const double error = (out.row(v) - truth.row(v)).norm();
      errors.push_back(error);
      if (rest.V(v, 1) < 0.1) feet_sum += error, ++feet_count;
    }
    worst_volume_change =
        std::max(worst_volume_change, std::abs(Volume(out, rest.F) / rest_volume - 1.0));
    truth_volume_change =
        std::max(truth_volume_change, std::abs(Volume(truth, rest.F) / rest_volume - 1.0));
  }
  double sum = 0;
  for (double e : errors) sum += e;
  std::sort(errors.begin(), errors.end());
  const double mean_mm = 1000 * sum / errors.size();
  const double p95_mm = 1000 * errors[errors.size() * 95 / 100];
  const double feet_mm = 1000 * feet_sum / std::max(feet_count, 1);
  EXPECT_LE(mean_mm, 15.0);
  EXPECT_LE(p95_mm, 40.0);
  EXPECT_LE(feet_mm, 20.0);
  // The goal is 3 % of rest; measured 4.2 % here (the true posed
  // body 1.4 %) and 6.4 % on the CMU walk at 100 K triangles (truth 3.5 %):
  // the goal is not met yet, this bounds what the method gives today.
  EXPECT_LE(worst_volume_change, 0.05);
  std::printf(
      "own rest body: mean %.1f mm, p95 %.1f mm, feet %.1f mm, volume %.2f %% (truth %.2f %%)\n",
      mean_mm, p95_mm, feet_mm, 100 * worst_volume_change, 100 * truth_volume_change);
}

TEST(FastMethod, TheSummarySaysWhichStrategyWasTimedAndChosen) {
  const WalkCase& walk = Walk();
  Retargeter fast(walk.performer.rest_mesh, walk.template_reference, walk.correspondences,
                  Options(RetargetMethod::kFast, PositionConstraints::kMarkers));
  const RetargetSetupSummary& summary = fast.setup_summary();
  EXPECT_THAT(summary.frame_strategy, HasSubstr(summary.harmonic_basis ? "basis" : "solves"));
  EXPECT_THAT(summary.frame_strategy_reason, HasSubstr("timed"));
  EXPECT_THAT(summary.frame_strategy_reason, HasSubstr("ms"));
  EXPECT_GT(summary.setup_seconds, 0);
  EXPECT_GT(summary.attached_vertices, 0);
  EXPECT_GT(summary.constraint_weight, 0);
}

// With num_threads 0 the thread count is timed at set-up and reported; the
// parallel parts are the same whatever it chooses, so the result matches an
// explicit thread count's.
TEST(FastMethod, ThreadsAreChosenByTimingAndReportedWithoutChangingTheResult) {
  const WalkCase& walk = Walk();
  const double diagonal = BoundingBoxDiagonal(walk.performer.rest_mesh.V);
  RetargetOptions automatic = Options(RetargetMethod::kFast, PositionConstraints::kMarkers);
  RetargetOptions two = automatic;
  two.num_threads = 2;
  Retargeter chosen(walk.performer.rest_mesh, walk.template_reference, walk.correspondences,
                    automatic);
  Retargeter fixed(walk.performer.rest_mesh, walk.template_reference, walk.correspondences, two);
  const RetargetSetupSummary& summary = chosen.setup_summary();
  EXPECT_GE(summary.frame_threads, 1);
  if (std::thread::hardware_concurrency() > 1) {
    EXPECT_THAT(summary.frame_strategy_reason, HasSubstr("threads: a frame on"));
    EXPECT_THAT(summary.frame_strategy, HasSubstr(" on " + std::to_string(summary.frame_threads)));
  }
  EXPECT_EQ(fixed.setup_summary().frame_threads, 2);
  EXPECT_THAT(fixed.setup_summary().frame_strategy_reason, Not(HasSubstr("threads:")));
  Vertices a, b;
  double worst = 0;
  for (int k = 0; k < walk.clip.NumFrames(); k += 3) {
    const Vertices posed = walk.template_body.Pose(walk.clip.poses[k]);
    chosen.Deform(posed, &a);
    fixed.Deform(posed, &b);
    worst = std::max(worst, (a - b).rowwise().norm().maxCoeff());
  }
  EXPECT_LT(worst, 1e-6 * diagonal);
}

TEST(PositionConstraints, BadWeightsAreRejectedWithAMessage) {
  for (double weight : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity(), 1e300}) {
    RetargetOptions options;
    options.constraint_weight = weight;
    std::string why;
    EXPECT_FALSE(options.IsValid(&why)) << weight;
    EXPECT_THAT(why, HasSubstr("constraint_weight")) << weight;
  }
  RetargetOptions none;
  none.constraints = PositionConstraints::kNone;
  std::string why;
  EXPECT_TRUE(none.IsValid(&why)) << why;
  const WalkCase& walk = Walk();
  RetargetOptions bad;
  bad.constraint_weight = -2;
  try {
    Retargeter retargeter(walk.performer.rest_mesh, walk.template_reference, walk.correspondences,
                          bad);
    ADD_FAILURE() << "a negative weight was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("constraint_weight"));
  }
}

}  // namespace
}  // namespace scanimate::retarget
