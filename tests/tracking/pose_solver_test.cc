// The pose solver and its costs (internal: tracking/src).
#include "pose_solver.h"

#include <cstdio>

#include <ceres/gradient_checker.h>

#include <gtest/gtest.h>

#include "tracker_test_support.h"

namespace scanimate::tracking::internal {
namespace {

const std::vector<const ceres::Manifold*>* kNoManifolds = nullptr;

const SimulatedClip& Clip() {
  static const SimulatedClip clip = SimulateWalk(sim::PersonPreset::kAverage, 8, 320, 240);
  return clip;
}

// Tracking one frame ahead: started at the previous frame's true pose, the
// fit lands near this frame's (measured 10-14 mm mean on frames 1, 5, 7).
TEST(PoseSolverTest, StepsOneFrameFromThePreviousPose) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const SimulatedClip& clip = Clip();
  const PerformerShape shape = TrueShape(clip.performer);
  TemplateBody body(shape.skeleton, shape.girths);
  PoseSolver solver(body, 24, EnergyWeights{}, 20.0);
  for (int f : {1, 5, 7}) {
    std::vector<ViewFrame> views;
    views.reserve(clip.calibration.cameras.size());
    for (std::size_t i = 0; i < clip.calibration.cameras.size(); ++i)
      views.emplace_back(clip.frames[f].masks[i], clip.calibration.cameras[i], ViewOptions{});
    std::vector<const ViewFrame*> used;
    for (const auto& v : views) used.push_back(&v);
    PoseVector pose = clip.poses[f - 1];
    const double before = solver.Overlaps(used, pose)[0];
    solver.Solve(used, {{{}, 3, 8}}, PosePrior{}, false, {}, &pose);
    const double after = solver.Overlaps(used, pose)[0];
    const JointError error =
        JointDistance(Skeleton(clip.performer.shape), clip.poses[f], body.skeleton(), pose);
    std::printf("frame %d from the pose of %d: cam0 IoU %.3f -> %.3f, mean %.1f mm, max %.1f mm\n",
                f, f - 1, before, after, 1e3 * error.mean, 1e3 * error.max);
    EXPECT_GT(after, before);
    EXPECT_LT(error.mean, 0.020);
    EXPECT_LT(error.max, 0.060);
  }
}

TEST(PoseSolverTest, StaysNearTheTruth) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const SimulatedClip& clip = Clip();
  const PerformerShape shape = TrueShape(clip.performer);
  TemplateBody body(shape.skeleton, shape.girths);
  PoseSolver solver(body, 24, EnergyWeights{}, 20.0);
  std::vector<ViewFrame> views;
  for (std::size_t i = 0; i < clip.calibration.cameras.size(); ++i)
    views.emplace_back(clip.frames[0].masks[i], clip.calibration.cameras[i], ViewOptions{});
  std::vector<const ViewFrame*> used;
  for (const auto& v : views) used.push_back(&v);
  const PoseVector truth = clip.poses[0];
  for (double noise : {0.0, 0.1}) {
    PoseVector pose = truth;
    for (int d = 6; d < kNumDofs; ++d) pose[d] += noise * ((d % 3) - 1);
    pose[0] += noise * 0.3;
    const auto before = solver.Overlaps(used, pose);
    const SolveResult result = solver.Solve(used, {{{}, 4, 8}}, PosePrior{}, false, {}, &pose);
    const auto after = solver.Overlaps(used, pose);
    const JointError error =
        JointDistance(Skeleton(clip.performer.shape), truth, body.skeleton(), pose);
    std::printf("noise %.2f: iou %.3f -> %.3f, cost %.3f, its %d, mean %.1f mm max %.1f mm\n",
                noise, before[0], after[0], result.cost, result.iterations, 1e3 * error.mean,
                1e3 * error.max);
    EXPECT_LT(error.mean, 0.03);
  }
}

// The views of the clip's first frame, all used.
struct Views {
  std::vector<ViewFrame> frames;
  std::vector<const ViewFrame*> used;
};
Views MakeViews(const SimulatedClip& clip) {
  Views views;
  views.frames.reserve(clip.calibration.cameras.size());
  for (std::size_t i = 0; i < clip.calibration.cameras.size(); ++i)
    views.frames.emplace_back(clip.frames[0].masks[i], clip.calibration.cameras[i], ViewOptions{});
  for (const auto& v : views.frames) views.used.push_back(&v);
  return views;
}

// A pose off the truth, so that model points fall outside the silhouettes.
PoseVector Perturbed(const PoseVector& truth) {
  PoseVector pose = truth;
  for (int d = 6; d < kNumDofs; ++d) pose[d] += 0.08 * ((d % 3) - 1);
  pose[0] += 0.03;
  return ClampToLimits(pose);
}

// The views' work on several threads changes nothing but the time: every
// residual is computed alone, so the fitted pose is the same to the bit.
TEST(PoseSolverTest, ThreadsGiveTheSamePose) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const SimulatedClip& clip = Clip();
  const PerformerShape shape = TrueShape(clip.performer);
  TemplateBody body(shape.skeleton, shape.girths);
  const Views views = MakeViews(clip);
  std::vector<PoseVector> poses;
  for (int threads : {1, 2}) {
    PoseSolver solver(body, 12, EnergyWeights{}, 20.0);
    solver.set_threads(threads);
    PoseVector pose = Perturbed(clip.poses[0]);
    solver.Solve(views.used, {{{}, 2, 5}}, PosePrior{}, false, {}, &pose);
    poses.push_back(pose);
    EXPECT_EQ(solver.Overlaps(views.used, pose),
              PoseSolver(body, 12, EnergyWeights{}, 20.0).Overlaps(views.used, pose));
  }
  EXPECT_EQ(poses[0], poses[1]);
}

// ceres::GradientChecker's Ridders differences start at 1 % of each
// parameter by default: steps that large carry model points across the
// silhouette outline, where the outside distance bends from flat zero to a
// slope (over one interpolation cell), and the extrapolation then disagrees
// with the exact Jacobian. Small initial steps see the smooth function.
ceres::NumericDiffOptions SmallSteps() {
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  return numeric;
}

// The terms of the clip's first frame at a pose off the truth, for `body`:
// both terms, the inside one weighted #points (residuals in pixels).
struct Probe {
  Views views;
  PoseVector pose;
  SilhouetteTerms terms;
};
Probe MakeProbe(const TemplateBody& body, int points_per_segment) {
  const SimulatedClip& clip = Clip();
  Probe probe{MakeViews(clip), Perturbed(clip.poses[0]), {}};
  const PoseSolver solver(body, points_per_segment, EnergyWeights{}, 20.0);
  const Mesh posed = solver.PosedMesh(probe.pose);
  probe.terms.views = probe.views.used;
  probe.terms.inside_vertices = SubsampleVertices(body, points_per_segment);
  probe.terms.matches = MatchContours(posed.V, solver.PosedNormals(probe.pose),
                                      RenderModel(posed, probe.views.used), probe.views.used, 20.0);
  probe.terms.weights = {static_cast<double>(probe.terms.inside_vertices.size()), 1.0};
  return probe;
}

TEST(PoseSolverTest, PoseCostPassesTheGradientChecker) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const PerformerShape shape = TrueShape(Clip().performer);
  TemplateBody body(shape.skeleton, shape.girths);
  const Probe probe = MakeProbe(body, 24);
  ASSERT_GT(probe.terms.matches.size(), 100u);
  const PoseSilhouetteCost cost(body, probe.terms);
  const double* parameters[] = {probe.pose.data()};
  std::vector<double> residuals(cost.num_residuals());
  ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), nullptr));
  int outside = 0;
  for (std::size_t r = 0; r < probe.views.used.size() * probe.terms.inside_vertices.size(); ++r)
    outside += residuals[r] > 0.5;
  EXPECT_GT(outside, 10) << "the probe should see model points outside the silhouettes";
  const ceres::GradientChecker checker(&cost, kNoManifolds, SmallSteps());
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 5e-3, &results)) << results.error_log.substr(0, 3000);
}

// The cost answers a repeated evaluation (Ceres's line search, then its
// candidate, at the same parameters) from its cache: the same residuals as
// a fresh evaluation, and a different pose is evaluated anew.
TEST(PoseSolverTest, RepeatedEvaluationsGiveTheSameResiduals) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const PerformerShape shape = TrueShape(Clip().performer);
  TemplateBody body(shape.skeleton, shape.girths);
  const Probe probe = MakeProbe(body, 12);
  PoseVector other = probe.pose;
  other[0] += 0.02;
  other[10] -= 0.05;
  auto evaluate = [](const PoseSilhouetteCost& cost, const PoseVector& pose) {
    const double* parameters[] = {pose.data()};
    std::vector<double> residuals(cost.num_residuals());
    EXPECT_TRUE(cost.Evaluate(parameters, residuals.data(), nullptr));
    return residuals;
  };
  const PoseSilhouetteCost cost(body, probe.terms);
  const std::vector<double> first = evaluate(cost, probe.pose);
  EXPECT_EQ(evaluate(cost, probe.pose), first);
  const std::vector<double> moved = evaluate(cost, other);
  EXPECT_NE(moved, first);
  EXPECT_EQ(moved, evaluate(PoseSilhouetteCost(body, probe.terms), other));
  EXPECT_EQ(evaluate(cost, probe.pose), first);
}

TEST(PoseSolverTest, ShapeCostPassesTheGradientChecker) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  TemplateBody body;
  const Probe probe = MakeProbe(body, 12);
  const ShapeSilhouetteCost cost(body, probe.terms);
  std::array<double, kNumShapeParameters> shape;
  for (int s = 0; s < kNumShapeParameters; ++s) shape[s] = 1.0 + 0.01 * (s % 5);
  const ceres::GradientChecker checker(&cost, kNoManifolds, SmallSteps());
  const double* parameters[] = {probe.pose.data(), shape.data()};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 5e-3, &results)) << results.error_log.substr(0, 3000);
}

}  // namespace
}  // namespace scanimate::tracking::internal
