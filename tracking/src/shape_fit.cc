// FitPerformerShape: per-bone length and girth scales fitted jointly with the
// poses of a few frames (docs/tracking.md "Performer shape").
#include <algorithm>
#include <cmath>
#include <numbers>

#include <ceres/normal_prior.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "pose_solver.h"
#include "scanimate/core/error.h"
#include "scanimate/tracking/tracker.h"
#include "silhouette_views.h"

namespace scanimate::tracking {
namespace {

using internal::kNumShapeBones;
using internal::kNumShapeParameters;

constexpr double kDeg = std::numbers::pi / 180.0;

// Both arms abducted like an A- or T-pose and straight, legs straight.
bool IsRestPose(const PoseVector& pose) {
  const int left = FirstDof(static_cast<int>(Bone::kLeftUpperArm));
  const int right = FirstDof(static_cast<int>(Bone::kRightUpperArm));
  const int left_elbow = FirstDof(static_cast<int>(Bone::kLeftForearm));
  const int right_elbow = FirstDof(static_cast<int>(Bone::kRightForearm));
  const int left_knee = FirstDof(static_cast<int>(Bone::kLeftShank));
  const int right_knee = FirstDof(static_cast<int>(Bone::kRightShank));
  auto near = [](double angle, double target_deg) {
    return std::abs(angle - target_deg * kDeg) < 15 * kDeg;
  };
  const bool arms = (near(pose[left], -45) && near(pose[right], -45)) ||
                    (near(pose[left], 0) && near(pose[right], 0));
  return arms && pose[left_elbow] < 20 * kDeg && pose[right_elbow] < 20 * kDeg &&
         pose[left_knee] < 15 * kDeg && pose[right_knee] < 15 * kDeg;
}

// Silhouettes barely show where a straight limb's joint is along it (a
// longer thigh with a shorter shank draws the same outline), so neighbouring
// bones' length scales are held together (sigma 0.02): people's proportions
// vary far less than their statures. Measured on tall_slim: without it the
// stature comes out right (1.889 of 1.900 m) but thigh and shank 30 mm
// either way, abdomen and chest 60 mm.
Eigen::MatrixXd ProportionPrior() {
  constexpr int kPelvis = 0, kAbdomen = 1, kChest = 2, kHead = 3, kUpperArm = 4, kForearm = 5,
                kHand = 6, kThigh = 7, kShank = 8, kFoot = 9;
  const std::pair<int, int> pairs[] = {{kThigh, kShank},   {kUpperArm, kForearm}, {kForearm, kHand},
                                       {kAbdomen, kChest}, {kPelvis, kAbdomen},   {kChest, kHead},
                                       {kShank, kFoot}};
  constexpr double kSigma = 0.02;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(std::size(pairs), kNumShapeParameters);
  for (std::size_t k = 0; k < std::size(pairs); ++k) {
    A(k, pairs[k].first) = 1.0 / kSigma;
    A(k, pairs[k].second) = -1.0 / kSigma;
  }
  return A;
}

PerformerShape ShapeFromScales(const PerformerShape& initial, const double* scale) {
  auto length = [&](Bone b) { return scale[internal::ShapeBoneOf(static_cast<int>(b))]; };
  auto girth = [&](Bone b) {
    return scale[kNumShapeBones + internal::ShapeBoneOf(static_cast<int>(b))];
  };
  PerformerShape shape = initial;
  BodyShape& s = shape.skeleton;
  s.hip_half_width *= girth(Bone::kPelvis);
  s.hip_drop *= length(Bone::kPelvis);
  s.pelvis_length *= length(Bone::kPelvis);
  s.abdomen_length *= length(Bone::kAbdomen);
  s.chest_length *= length(Bone::kChest);
  s.shoulder_height *= length(Bone::kChest);
  s.shoulder_half_width *= girth(Bone::kChest);
  s.head_length *= length(Bone::kHead);
  s.upper_arm_length *= length(Bone::kLeftUpperArm);
  s.forearm_length *= length(Bone::kLeftForearm);
  s.hand_length *= length(Bone::kLeftHand);
  s.thigh_length *= length(Bone::kLeftThigh);
  s.shank_length *= length(Bone::kLeftShank);
  s.ankle_height *= girth(Bone::kLeftFoot);
  s.foot_length *= length(Bone::kLeftFoot);
  s.heel_length *= length(Bone::kLeftFoot);
  for (int bone = 0; bone < kNumBones; ++bone) {
    const double g = girth(static_cast<Bone>(bone));
    SegmentGirth& segment = shape.girths.bone[bone];
    segment.near_width *= g;
    segment.near_thickness *= g;
    segment.far_width *= g;
    segment.far_thickness *= g;
  }
  return shape;
}

}  // namespace

PerformerShape FitPerformerShape(const Calibration& calibration,
                                 const std::vector<TrackingFrame>& frames,
                                 const PerformerShape& initial) {
  if (frames.empty()) throw InputError("shape fit: no frames");
  // Poses of the initial shape first.
  Tracker tracker(calibration, initial);
  std::vector<PoseVector> poses;
  std::vector<int> good;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const FrameReport report = tracker.Track(frames[f]);
    poses.push_back(report.pose);
    if (!report.lost && report.views_used >= 2) good.push_back(static_cast<int>(f));
  }
  if (good.empty()) throw InputError("shape fit: no frame has enough usable views");
  std::vector<int> chosen;
  if (IsRestPose(poses[good.front()])) {
    for (int f : good) {
      if (chosen.size() < 3 && IsRestPose(poses[f])) chosen.push_back(f);
    }
  } else {
    const std::size_t wanted = std::min<std::size_t>(6, good.size());
    for (std::size_t k = 0; k < wanted; ++k) chosen.push_back(good[k * good.size() / wanted]);
  }

  const TemplateBody& body = tracker.body();
  internal::PoseSolver helper(body, 12, internal::EnergyWeights{}, 20.0);
  const std::vector<int> inside = internal::SubsampleVertices(body, 12);
  internal::ViewOptions view_options;
  int width = 0;
  for (const Camera& camera : calibration.cameras) width = std::max(width, camera.intrinsics.width);
  view_options.overlap_scale = std::max(1, width / 320);
  view_options.distance_scale = std::max(1, width / 320);
  std::vector<std::vector<internal::ViewFrame>> views(chosen.size());
  std::vector<std::vector<const internal::ViewFrame*>> used(chosen.size());
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    const TrackingFrame& frame = frames[chosen[k]];
    views[k].reserve(calibration.cameras.size());
    for (std::size_t i = 0; i < calibration.cameras.size(); ++i)
      views[k].emplace_back(frame.masks[i], calibration.cameras[i], view_options);
    for (const auto& view : views[k]) {
      if (view.used()) used[k].push_back(&view);
    }
  }

  std::array<double, kNumShapeParameters> scale;
  scale.fill(1.0);
  const auto& dofs = Dofs();
  for (int round = 0; round < 10; ++round) {
    ceres::Problem problem;
    std::array<double, kNumBones> length, girth;
    internal::ExpandShapeScales(scale.data(), length.data(), girth.data());
    for (std::size_t k = 0; k < chosen.size(); ++k) {
      PoseVector& pose = poses[chosen[k]];
      Mesh posed{Vertices(body.num_vertices(), 3), body.zero_pose_mesh().F};
      body.PoseScaledVertices<double>(pose.data(), length.data(), girth.data(), posed.V.data());
      const internal::ModelViews model = internal::RenderModel(posed, used[k]);
      std::vector<internal::ContourMatch> matches =
          internal::MatchContours(posed.V, helper.PosedNormals(pose), model, used[k], 20.0);
      problem.AddResidualBlock(
          new internal::ShapeSilhouetteCost(
              body, {used[k], inside, std::move(matches), internal::EnergyWeights{}}),
          nullptr, pose.data(), scale.data());
      for (int d = 0; d < kNumDofs; ++d) {
        if (std::isfinite(dofs[d].lower))
          problem.SetParameterLowerBound(pose.data(), d, dofs[d].lower);
        if (std::isfinite(dofs[d].upper))
          problem.SetParameterUpperBound(pose.data(), d, dofs[d].upper);
      }
    }
    // A weak pull towards the initial shape keeps unseen proportions put.
    const Eigen::MatrixXd A =
        Eigen::MatrixXd::Identity(kNumShapeParameters, kNumShapeParameters) * 0.5;
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(kNumShapeParameters);
    problem.AddResidualBlock(new ceres::NormalPrior(A, b), nullptr, scale.data());
    problem.AddResidualBlock(new ceres::NormalPrior(ProportionPrior(), b), nullptr, scale.data());
    for (int s = 0; s < kNumShapeParameters; ++s) {
      problem.SetParameterLowerBound(scale.data(), s, 0.6);
      problem.SetParameterUpperBound(scale.data(), s, 1.6);
    }
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.max_num_iterations = 20;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
  }
  return ShapeFromScales(initial, scale.data());
}

}  // namespace scanimate::tracking
