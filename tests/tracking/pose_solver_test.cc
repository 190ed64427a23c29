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
  static const SimulatedClip clip = SimulateWalk(sim::PersonPreset::kAverage, 1, 320, 240);
  return clip;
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

TEST(PoseSolverTest, PoseCostJacobianMatchesNumericDifferences) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const SimulatedClip& clip = Clip();
  const PerformerShape shape = TrueShape(clip.performer);
  TemplateBody body(shape.skeleton, shape.girths);
  const Views views = MakeViews(clip);
  const PoseVector pose = Perturbed(clip.poses[0]);
  PoseSolver solver(body, 24, EnergyWeights{}, 20.0);
  const Mesh posed = solver.PosedMesh(pose);
  std::vector<ContourMatch> matches = MatchContours(
      posed.V, solver.PosedNormals(pose), RenderModel(posed, views.used), views.used, 20.0);
  ASSERT_GT(matches.size(), 100u);
  const PoseSilhouetteCost cost(body, views.used, SubsampleVertices(body, 24), matches,
                                EnergyWeights{});
  ceres::NumericDiffOptions numeric;
  numeric.relative_step_size = 1e-5;
  ceres::GradientChecker checker(&cost, kNoManifolds, numeric);
  const double* parameters[] = {pose.data()};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 1e-5, &results)) << results.error_log.substr(0, 300);
  {
    const auto& a = results.jacobians[0];
    const auto& n = results.numeric_jacobians[0];
    int shown = 0;
    for (int r = 0; r < a.rows() && shown < 10; r += (r < 3000 ? 1 : 1)) {
      if (std::abs(results.residuals[r]) < 0.05) continue;
      const double err = (a.row(r) - n.row(r)).norm() / (1e-9 + n.row(r).norm());
      if (err > 1e-3) {
        ++shown;
        int c;
        (a.row(r) - n.row(r)).cwiseAbs().maxCoeff(&c);
        std::printf("row %d of %d res %g col %d user %g num %g\n", r, (int)a.rows(),
                    results.residuals[r], c, a(r, c), n(r, c));
        {
          PoseVector p1 = pose, p2 = pose;
          p1[c] += 1e-6;
          p2[c] -= 1e-6;
          std::vector<double> r1(cost.num_residuals()), r2(cost.num_residuals());
          const double* q1[] = {p1.data()};
          const double* q2[] = {p2.data()};
          cost.Evaluate(q1, r1.data(), nullptr);
          cost.Evaluate(q2, r2.data(), nullptr);
          std::printf("   my numeric %g (r+ %g r- %g)\n", (r1[r] - r2[r]) / 2e-6, r1[r], r2[r]);
        }
      }
    }
  }
  double outside = 0.0;
  for (int r = 0; r < 8 * static_cast<int>(SubsampleVertices(body, 24).size()); ++r)
    outside += results.residuals[r] != 0.0;
  EXPECT_GT(outside, 10) << "the probe should see model points outside the silhouettes";
}

TEST(PoseSolverTest, ShapeCostJacobianMatchesNumericDifferences) {
  std::string why;
  if (OpenGlMissing(&why)) GTEST_SKIP() << why;
  const SimulatedClip& clip = Clip();
  TemplateBody body;
  const Views views = MakeViews(clip);
  const PoseVector pose = Perturbed(clip.poses[0]);
  PoseSolver solver(body, 24, EnergyWeights{}, 20.0);
  const Mesh posed = solver.PosedMesh(pose);
  std::vector<ContourMatch> matches = MatchContours(
      posed.V, solver.PosedNormals(pose), RenderModel(posed, views.used), views.used, 20.0);
  const ShapeSilhouetteCost cost(body, views.used, SubsampleVertices(body, 12), matches,
                                 EnergyWeights{});
  std::array<double, kNumShapeParameters> shape;
  for (int s = 0; s < kNumShapeParameters; ++s) shape[s] = 1.0 + 0.01 * (s % 5);
  ceres::NumericDiffOptions numeric;
  numeric.relative_step_size = 1e-5;
  ceres::GradientChecker checker(&cost, kNoManifolds, numeric);
  const double* parameters[] = {pose.data(), shape.data()};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(parameters, 1e-5, &results)) << results.error_log.substr(0, 6000);
}

}  // namespace
}  // namespace scanimate::tracking::internal
namespace scanimate::tracking::internal {
TEST(PoseSolverTest, DebugDistance) {
  const SimulatedClip& clip = Clip();
  ViewFrame view(clip.frames[0].masks[0], clip.calibration.cameras[0], ViewOptions{});
  int bad = 0;
  for (double u = 100; u < 220; u += 0.37) {
    const double v = 120.3;
    double d, du, dv, d1, d2;
    view.OutsideDistance(u, v, &d, &du, &dv);
    view.OutsideDistance(u + 1e-5, v, &d1, nullptr, nullptr);
    view.OutsideDistance(u - 1e-5, v, &d2, nullptr, nullptr);
    const double num = (d1 - d2) / 2e-5;
    if (std::abs(num - du) > 1e-3 && bad++ < 10)
      std::printf("u %.2f d %.4f du %.4f num %.4f\n", u, d, du, num);
  }
  EXPECT_EQ(bad, 0);
}
}  // namespace scanimate::tracking::internal
