// GenerateWalk: footprints round a circle, the feet planted on them, the
// pelvis carried along the path, the legs solved by inverse kinematics.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "pose_fit.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/motion.h"

namespace scanimate::sim {
using tracking::BodyShape;
using tracking::Bone;
using tracking::DofKind;
using tracking::Dofs;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::PoseVector;
using tracking::Skeleton;
using tracking::TPose;

namespace {

constexpr double kPi = std::numbers::pi;
double Deg(double degrees) { return degrees * kPi / 180.0; }
int B(Bone bone) { return static_cast<int>(bone); }

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

Eigen::Vector3d Forward(double yaw) { return {std::sin(yaw), 0.0, std::cos(yaw)}; }
Eigen::Vector3d Left(double yaw) { return {std::cos(yaw), 0.0, -std::sin(yaw)}; }
Eigen::Matrix3d Yaw(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Pitch(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

int DofIndex(std::string_view name) {
  const auto& dofs = Dofs();
  for (int d = 0; d < kNumDofs; ++d) {
    if (dofs[d].name == name) return d;
  }
  throw std::logic_error("walk: no degree of freedom " + std::string(name));
}

struct FootTarget {
  Eigen::Vector3d ankle;
  Eigen::Vector3d toe;
};

}  // namespace

bool WalkOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = "walk options: " + message;
    return false;
  };
  if (!(duration_s > 0.0 && duration_s < 3600.0)) return fail("duration_s must be in (0, 3600)");
  if (!(fps >= 1.0 && fps <= 1000.0)) return fail("fps must be in [1, 1000]");
  if (!(speed_m_s > 0.1 && speed_m_s <= 2.0)) return fail("speed_m_s must be in (0.1, 2]");
  if (!(step_length_m >= 0.2 &&
        step_length_m <= 0.45 * (shape.thigh_length + shape.shank_length) * 2.0))
    return fail("step_length_m must be in [0.2, 0.9 leg lengths]");
  if (!(turn_radius_m >= 0.5 && turn_radius_m < 1000.0))
    return fail("turn_radius_m must be in [0.5, 1000)");
  std::string shape_why;
  if (!shape.IsValid(&shape_why)) return fail(shape_why);
  return true;
}

MotionClip GenerateWalk(const WalkOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  std::mt19937 rng(options.seed);
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(rng()) / 4294967296.0);
  };
  const BodyShape& shape = options.shape;
  const Skeleton skeleton(shape);
  const double turn = (rng() & 1u) ? 1.0 : -1.0;  // +1: turn left (counter-clockwise from above)
  const double arm_swing = Deg(uniform(18.0, 26.0));
  const double elbow_bend = Deg(uniform(12.0, 20.0));
  const double pelvis_twist = Deg(uniform(4.0, 7.0));
  const double step_phase = uniform(0.0, 1.0);
  const int first_side = (rng() & 1u) ? 1 : -1;  // +1: footprint 0 is the left foot

  const double L = options.step_length_m;
  const double v = options.speed_m_s;
  const double R = options.turn_radius_m;
  const double T = L / v;               // one step
  const double stance_half = 0.6 * T;   // stance lasts 60% of the two-step cycle
  const double heel_pitch = Deg(25.0);  // heel raised at toe-off
  const double clearance = 0.05;        // ankle lift in mid-swing, metres
  const double half_width = 0.85 * shape.hip_half_width;
  const double h = shape.ankle_height;

  auto heading = [&](double u) { return turn * u / R; };
  auto path = [&](double u) {
    return Eigen::Vector3d(-turn * R * std::cos(u / R), 0.0, R * std::sin(u / R));
  };

  // Footprint k: arc position u_k, mid-stance time t_k, side +1 left / -1 right.
  auto footprint_u = [&](long k) { return (static_cast<double>(k) + step_phase) * L; };
  auto side_of = [&](long k) { return (k % 2 == 0) ? first_side : -first_side; };
  auto flat_ankle = [&](long k) {
    const double u = footprint_u(k);
    const double yaw = heading(u);
    return Eigen::Vector3d(path(u) + side_of(k) * half_width * Left(yaw) +
                           Eigen::Vector3d(0, h, 0));
  };
  const Eigen::Vector3d foot_vector(0.0, -h, shape.foot_length);  // ankle to toe tip, foot frame
  auto stance_target = [&](long k, double t) {
    const double tk = footprint_u(k) / v;
    const double tau = (t - tk) / stance_half;  // -1 landing .. +1 toe-off
    const double pitch = heel_pitch * SmoothStep((tau - 0.1) / 0.9);
    const double yaw = heading(footprint_u(k));
    const Eigen::Vector3d toe = flat_ankle(k) + Yaw(yaw) * foot_vector;
    return FootTarget{toe - Yaw(yaw) * Pitch(pitch) * foot_vector, toe};
  };
  // The foot of `side` at time t.
  auto foot_target = [&](int side, double t) {
    // Its latest footprint that has landed.
    const double u = v * t;
    long k = static_cast<long>(std::floor(u / L - step_phase)) + 2;
    while (side_of(k) != side || footprint_u(k) / v - stance_half > t) --k;
    const double tk = footprint_u(k) / v;
    if (t <= tk + stance_half) return stance_target(k, t);
    const double lift = tk + stance_half;
    const double land = footprint_u(k + 2) / v - stance_half;
    const double sigma = (t - lift) / (land - lift);
    const double s = SmoothStep(sigma);
    const FootTarget a = stance_target(k, lift);
    const Eigen::Vector3d b = flat_ankle(k + 2);
    const double yaw = (1.0 - s) * heading(footprint_u(k)) + s * heading(footprint_u(k + 2));
    const double pitch = heel_pitch * (1.0 - s);
    const Eigen::Vector3d ankle =
        (1.0 - s) * a.ankle + s * b + Eigen::Vector3d(0, clearance * std::sin(kPi * sigma), 0);
    return FootTarget{ankle, ankle + Yaw(yaw) * Pitch(pitch) * foot_vector};
  };

  const int count = static_cast<int>(std::floor(options.duration_s * options.fps + 1e-9)) + 1;
  std::vector<double> times(count);
  for (int f = 0; f < count; ++f) times[f] = f / options.fps;

  // Pelvis path, twist and height.
  std::vector<FootTarget> left_feet(count), right_feet(count);
  std::vector<double> phase(count);  // left foot ahead of the right, in steps
  std::vector<double> height_cap(count);
  const double leg_reach = 0.985 * (shape.thigh_length + shape.shank_length);
  const double nominal_height = shape.PelvisHeight() - 0.01;
  for (int f = 0; f < count; ++f) {
    const double t = times[f];
    left_feet[f] = foot_target(1, t);
    right_feet[f] = foot_target(-1, t);
    const double yaw = heading(v * t);
    phase[f] = (left_feet[f].ankle - right_feet[f].ankle).dot(Forward(yaw)) / L;
    double cap = nominal_height;
    const Eigen::Vector3d pelvis = path(v * t);
    for (int side : {1, -1}) {
      const Eigen::Vector3d& ankle = side > 0 ? left_feet[f].ankle : right_feet[f].ankle;
      const Eigen::Vector3d hip = pelvis + side * shape.hip_half_width * Left(yaw);
      const double horizontal = std::hypot(hip.x() - ankle.x(), hip.z() - ankle.z());
      const double vertical =
          std::sqrt(std::max(leg_reach * leg_reach - horizontal * horizontal, 0.0));
      cap = std::min(cap, ankle.y() + vertical + shape.hip_drop);
    }
    height_cap[f] = cap;
  }
  // A smooth height under the cap: a moving minimum, then a moving average
  // over a window no wider.
  const int window = std::max(1, static_cast<int>(std::lround(0.12 * options.fps)));
  std::vector<double> lowest(count), pelvis_height(count);
  for (int f = 0; f < count; ++f) {
    lowest[f] = height_cap[f];
    for (int g = std::max(0, f - window); g <= std::min(count - 1, f + window); ++g)
      lowest[f] = std::min(lowest[f], height_cap[g]);
  }
  for (int f = 0; f < count; ++f) {
    double sum = 0.0;
    int n = 0;
    for (int g = std::max(0, f - window); g <= std::min(count - 1, f + window); ++g) {
      sum += lowest[g];
      ++n;
    }
    pelvis_height[f] = sum / n;
  }

  internal::PoseFitter fitter(shape);
  const auto& dofs = Dofs();
  for (int d = 0; d < kNumDofs; ++d) {
    if (dofs[d].kind == DofKind::kRotation && std::isfinite(dofs[d].lower)) {
      fitter.lower[d] = dofs[d].lower;
      fitter.upper[d] = dofs[d].upper;
    }
  }
  fitter.fixed.fill(true);
  for (Bone bone : {Bone::kLeftThigh, Bone::kLeftShank, Bone::kLeftFoot, Bone::kRightThigh,
                    Bone::kRightShank, Bone::kRightFoot})
    fitter.fixed[B(bone)] = false;
  const int dof_left_abduction = DofIndex("left_hip_abduction");
  const int dof_right_abduction = DofIndex("right_hip_abduction");
  const int dof_left_inversion = DofIndex("left_ankle_inversion");
  const int dof_right_inversion = DofIndex("right_ankle_inversion");

  MotionClip clip;
  clip.fps = options.fps;
  clip.shape = shape;
  PoseVector previous = TPose();
  previous[DofIndex("left_knee_flexion")] = 0.2;
  previous[DofIndex("right_knee_flexion")] = 0.2;
  for (int f = 0; f < count; ++f) {
    const double t = times[f];
    const double u = v * t;
    const double yaw = heading(u);
    const double d = std::clamp(phase[f], -1.5, 1.5);  // > 0: left leg ahead
    // Lateral sway towards the stance foot: the lower foot.
    const double sway =
        0.02 *
        std::clamp((right_feet[f].ankle.y() - left_feet[f].ankle.y()) / clearance, -1.0, 1.0);
    PoseVector pose = previous;
    const Eigen::Vector3d pelvis =
        path(u) + sway * Left(yaw) + Eigen::Vector3d(0, pelvis_height[f], 0);
    pose.head<3>() = pelvis - Eigen::Vector3d(0, shape.PelvisHeight(), 0);
    pose[3] = yaw - pelvis_twist * d;
    pose[4] = Deg(4.0);                // pelvis tilted forward
    pose[5] = Deg(3.0) * sway / 0.02;  // the swing side drops
    pose[DofIndex("spine_flexion")] = Deg(2.0);
    pose[DofIndex("spine_twist")] = 0.8 * pelvis_twist * d;
    pose[DofIndex("chest_twist")] = 0.8 * pelvis_twist * d;
    pose[DofIndex("chest_lateral")] = -Deg(3.0) * sway / 0.02;
    pose[DofIndex("neck_twist")] = -0.6 * pelvis_twist * d;
    pose[DofIndex("neck_flexion")] = Deg(3.0);
    for (int side : {1, -1}) {
      const std::string prefix = side > 0 ? "left_" : "right_";
      // An arm swings forward when the opposite leg does.
      const double forward = -side * d;
      pose[DofIndex(prefix + "shoulder_abduction")] = -Deg(78.0);
      pose[DofIndex(prefix + "shoulder_flexion")] = arm_swing * forward + Deg(3.0);
      pose[DofIndex(prefix + "shoulder_twist")] = 0.0;
      pose[DofIndex(prefix + "elbow_flexion")] = elbow_bend + Deg(10.0) * std::max(forward, 0.0);
      pose[DofIndex(prefix + "wrist_flexion")] = Deg(5.0);
      pose[DofIndex(prefix + "wrist_deviation")] = 0.0;
    }
    fitter.positions = {
        {B(Bone::kLeftFoot), left_feet[f].ankle, 100.0},
        {internal::kNumPoints / 2 + B(Bone::kLeftFoot), left_feet[f].toe, 100.0},
        {B(Bone::kRightFoot), right_feet[f].ankle, 100.0},
        {internal::kNumPoints / 2 + B(Bone::kRightFoot), right_feet[f].toe, 100.0},
    };
    fitter.prior = pose;
    fitter.prior_weight.setConstant(0.01);
    for (int dof :
         {dof_left_abduction, dof_right_abduction, dof_left_inversion, dof_right_inversion}) {
      fitter.prior[dof] = 0.0;
      fitter.prior_weight[dof] = 0.05;
    }
    fitter.Fit(&pose);
    clip.poses.push_back(pose);
    previous = pose;
  }
  return clip;
}

}  // namespace scanimate::sim
