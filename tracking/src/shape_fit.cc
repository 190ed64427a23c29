// FitPerformerShape: per-bone length and girth scales fitted jointly with the
// poses of a few frames (docs/tracking.md "Performer shape").
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <vector>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>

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

// The stature (metres) the silhouettes of one frame show: the highest
// silhouette pixel of each view back-projected onto the vertical line
// through the performer (the silhouettes' centroid rays' meeting point),
// the median over the views; nullopt with fewer than 3 usable views.
std::optional<double> SilhouetteStature(const Calibration& calibration,
                                        const TrackingFrame& frame) {
  struct Top {
    Eigen::Vector3d centre, centroid_ray, top_ray;
  };
  std::vector<Top> views;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < calibration.cameras.size() && i < frame.masks.size(); ++i) {
    const cv::Mat& mask = frame.masks[i];
    if (mask.empty()) continue;
    const double coverage = static_cast<double>(cv::countNonZero(mask)) / mask.total();
    if (coverage < 0.0005 || coverage > 0.6) continue;
    int top = -1;
    for (int y = 0; y < mask.rows && top < 0; ++y) {
      if (cv::countNonZero(mask.row(y)) > 0) top = y;
    }
    // A silhouette cut off by the image's top edge shows no head top.
    if (top <= 0) continue;
    // The top row's silhouette pixels' mean column.
    double column = 0.0;
    int count = 0;
    for (int x = 0; x < mask.cols; ++x) {
      if (mask.at<unsigned char>(top, x) != 0) {
        column += x;
        ++count;
      }
    }
    const Camera& camera = calibration.cameras[i];
    const cv::Moments moments = cv::moments(mask, true);
    const Eigen::Vector2d centroid(moments.m10 / moments.m00, moments.m01 / moments.m00);
    Top view{camera.CentreInWorld(), internal::PixelRay(camera, centroid),
             internal::PixelRay(camera, Eigen::Vector2d(column / count, top - 0.5))};
    const Eigen::Matrix3d P =
        Eigen::Matrix3d::Identity() - view.centroid_ray * view.centroid_ray.transpose();
    A += P;
    b += P * view.centre;
    views.push_back(view);
  }
  if (views.size() < 3) return std::nullopt;
  const Eigen::Vector3d performer = A.ldlt().solve(b);
  std::vector<double> heights;
  for (const Top& view : views) {
    // The point of the top ray at the performer's horizontal distance (y up).
    const Eigen::Vector2d d(view.top_ray.x(), view.top_ray.z());
    const Eigen::Vector2d c(view.centre.x() - performer.x(), view.centre.z() - performer.z());
    if (d.squaredNorm() < 1e-12) continue;
    const double t = -c.dot(d) / d.squaredNorm();
    heights.push_back(view.centre.y() + t * view.top_ray.y());
  }
  if (heights.empty()) return std::nullopt;
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  return heights[heights.size() / 2];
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
  // The initial shape scaled to the stature the silhouettes show: tracked
  // with the template's 1.75 m, a child's or a short performer's poses come
  // out wrong and the joint fit starts from them (measured: hips 12 cm high).
  PerformerShape start = initial;
  for (const TrackingFrame& frame : frames) {
    const std::optional<double> stature = SilhouetteStature(calibration, frame);
    if (!stature) continue;
    const double s = std::clamp(*stature / initial.skeleton.Height(), 0.6, 1.4);
    start.skeleton = initial.skeleton.ScaledToHeight(s * initial.skeleton.Height());
    start.girths = initial.girths.ScaledGirths(s);
    break;
  }
  // Poses of the starting shape first.
  Tracker tracker(calibration, start);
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
  return ShapeFromScales(start, scale.data());
}

}  // namespace scanimate::tracking
