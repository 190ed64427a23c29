// The tracker: per frame, prepare the views, start from the prediction of
// the previous frames (or a global search), fit, test for loss.
#include "scanimate/tracking/tracker.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>

#include "pose_solver.h"
#include "scanimate/core/error.h"
#include "silhouette_views.h"

namespace scanimate::tracking {

using internal::PosePrior;
using internal::PoseSolver;
using internal::SolveStage;
using internal::ViewFrame;

bool TrackerOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why) *why = "tracker options: " + text;
    return false;
  };
  if (max_iterations < 1 || max_iterations > 1000) return fail("max_iterations must be in 1..1000");
  if (!(frame_budget_ms >= 0.0) || !std::isfinite(frame_budget_ms))
    return fail("frame_budget_ms must be a finite number >= 0");
  if (!(lost_iou >= 0.0 && lost_iou <= 1.0)) return fail("lost_iou must be in [0, 1]");
  if (!(min_view_coverage >= 0.0 && min_view_coverage < max_view_coverage &&
        max_view_coverage <= 1.0))
    return fail("need 0 <= min_view_coverage < max_view_coverage <= 1");
  if (threads < 1 || threads > 256) return fail("threads must be in 1..256");
  if (leg_restarts < 0 || leg_restarts > 4) return fail("leg_restarts must be in 0..4");
  return true;
}

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Bones of the hierarchical start: root, then torso and head, then limbs.
const std::vector<int> kRootBones = {static_cast<int>(Bone::kPelvis)};
const std::vector<int> kTorsoBones = {
    static_cast<int>(Bone::kPelvis), static_cast<int>(Bone::kAbdomen),
    static_cast<int>(Bone::kChest), static_cast<int>(Bone::kHead)};

TemplateBody MakeBody(const PerformerShape& shape) {
  std::string why;
  if (!shape.IsValid(&why)) throw InputError("performer shape: " + why);
  return TemplateBody(shape.skeleton, shape.girths);
}

// The point nearest (least squares) to the rays through each view's
// silhouette centroid.
Eigen::Vector3d CentroidRayIntersection(const std::vector<const ViewFrame*>& views) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const ViewFrame* view : views) {
    const Eigen::Vector3d c = view->camera().CentreInWorld();
    const Eigen::Vector3d d = internal::PixelRay(view->camera(), view->centroid());
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * c;
  }
  if (views.size() < 2) {
    // One ray: the point on it 3.5 m away (the rig's radius).
    const ViewFrame& view = *views.front();
    return view.camera().CentreInWorld() + 3.5 * internal::PixelRay(view.camera(), view.centroid());
  }
  return A.ldlt().solve(b);
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / values.size();
}

}  // namespace

struct Tracker::Impl {
  Impl(const Calibration& calibration_in, const PerformerShape& shape,
       const TrackerOptions& options_in)
      : calibration(calibration_in),
        options(options_in),
        body(MakeBody(shape)),
        solver(body, 12, internal::EnergyWeights{}, 20.0) {
    solver.set_threads(options.threads);
  }

  Calibration calibration;
  TrackerOptions options;
  TemplateBody body;
  PoseSolver solver;
  std::vector<PoseVector> history;           // the last good poses, newest last
  std::vector<std::int64_t> history_frames;  // their frame indices
  bool need_global = true;
  double recent_iou = 0.0;  // the best mean IoU of the recent frames, decaying 2 % a frame
  bool resumed = false;     // the history came from Resume(): its first fit is checked

  internal::ViewOptions ViewOptions() const {
    internal::ViewOptions view;
    view.min_coverage = options.min_view_coverage;
    view.max_coverage = options.max_view_coverage;
    // Overlap tests on about 160 pixels across, the distance transform on
    // about 320 (measured: finer costs time and gains nothing).
    int width = 0;
    for (const Camera& camera : calibration.cameras)
      width = std::max(width, camera.intrinsics.width);
    view.overlap_scale = std::max(1, width / 320);
    view.distance_scale = std::max(1, width / 320);
    return view;
  }

  // Frames from the last good pose to `frame_index` (1 when consecutive;
  // more when a live tracker skipped sets to keep up).
  double Gap(std::int64_t frame_index) const {
    return static_cast<double>(std::max<std::int64_t>(1, frame_index - history_frames.back()));
  }

  // The last velocity carried over the gap: frames apart as the poses were,
  // it is the last step, damped.
  PoseVector Predict(std::int64_t frame_index) const {
    if (history.size() < 2) return history.back();
    const PoseVector& last = history.back();
    const PoseVector& before = history[history.size() - 2];
    const double step = static_cast<double>(std::max<std::int64_t>(
        1, history_frames.back() - history_frames[history_frames.size() - 2]));
    return ClampToLimits(last + (0.8 * (Gap(frame_index) / step)) * (last - before));
  }

  // The prior widens with the gap (the prediction's error grows with it).
  PosePrior TemporalPrior(const PoseVector& prediction, double gap) const {
    PosePrior prior;
    prior.active = true;
    prior.mean = prediction;
    const double widen = std::sqrt(gap);
    for (int d = 0; d < kNumDofs; ++d) {
      const double sigma = (Dofs()[d].kind == DofKind::kTranslation ? 0.10 : 0.35) * widen;
      prior.inverse_sigma[d] = 1.0 / sigma;
    }
    return prior;
  }

  // Root position from the silhouettes, several headings and canonical
  // poses, each fitted coarsely; the best by overlap is refined.
  PoseVector GlobalSearch(const std::vector<const ViewFrame*>& views, bool has_deadline,
                          std::chrono::steady_clock::time_point deadline, int* iterations) {
    const Eigen::Vector3d centre = CentroidRayIntersection(views);
    const Eigen::Vector3d zero_root = body.skeleton().offsets()[kRootBone];
    std::vector<PoseVector> starts;
    // Legs bent as in a step or a crouch: straight-legged starts do not
    // reach knees bent past about 50 degrees (measured on the walk's first
    // frame).
    PoseVector bent = APose(80.0);
    for (Bone thigh : {Bone::kLeftThigh, Bone::kRightThigh}) {
      bent[FirstDof(static_cast<int>(thigh))] = 0.5;
      bent[FirstDof(static_cast<int>(thigh) + 1)] = 1.0;
      bent[FirstDof(static_cast<int>(thigh) + 2)] = 0.4;
    }
    bent[1] = -0.08;
    for (const PoseVector& canonical : {APose(80.0), APose(45.0), TPose(), bent}) {
      for (int k = 0; k < 8; ++k) {
        PoseVector pose = canonical;
        pose[0] = centre.x() - zero_root.x();
        pose[1] = canonical[1];
        pose[2] = centre.z() - zero_root.z();
        pose[3] = k * 45.0 * kDeg;
        starts.push_back(pose);
      }
    }
    const std::vector<SolveStage> coarse = {{kRootBones, 1, 6}};
    double best_score = -1.0;
    PoseVector best = starts.front();
    std::vector<std::pair<double, PoseVector>> scored;
    for (PoseVector pose : starts) {
      const auto result = solver.Solve(views, coarse, PosePrior{}, has_deadline, deadline, &pose);
      *iterations += result.iterations;
      scored.emplace_back(Mean(solver.Overlaps(views, pose)), pose);
    }
    std::sort(scored.begin(), scored.end(),
              [](const auto& a, const auto& b) { return a.first > b.first; });
    const std::vector<SolveStage> refine = {{kRootBones, 1, 5}, {kTorsoBones, 1, 5}, {{}, 5, 10}};
    for (std::size_t i = 0; i < std::min<std::size_t>(3, scored.size()); ++i) {
      PoseVector pose = scored[i].second;
      const auto result = solver.Solve(views, refine, PosePrior{}, has_deadline, deadline, &pose);
      *iterations += result.iterations;
      const double score = Mean(solver.Overlaps(views, pose));
      if (score > best_score) {
        best_score = score;
        best = pose;
      }
    }
    return best;
  }
};

Tracker::Tracker(const Calibration& calibration, const PerformerShape& shape,
                 const TrackerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (calibration.cameras.empty()) throw InputError("tracker: the calibration has no cameras");
  impl_ = std::make_unique<Impl>(calibration, shape, options);
}

Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

const TemplateBody& Tracker::body() const { return impl_->body; }
const Calibration& Tracker::calibration() const { return impl_->calibration; }

TrackerState Tracker::State() const {
  const Impl& impl = *impl_;
  TrackerState state;
  if (impl.need_global) return state;
  state.frames = impl.history_frames;
  state.poses = impl.history;
  state.recent_iou = impl.recent_iou;
  return state;
}

void Tracker::Resume(const TrackerState& state) {
  if (state.frames.size() != state.poses.size())
    throw InputError("tracker state: " + std::to_string(state.frames.size()) + " frames for " +
                     std::to_string(state.poses.size()) + " poses");
  for (std::size_t k = 0; k < state.poses.size(); ++k) {
    if (!state.poses[k].allFinite())
      throw InputError("tracker state: pose " + std::to_string(k) + " is not finite");
    if (k > 0 && state.frames[k] <= state.frames[k - 1])
      throw InputError("tracker state: frame indices not ascending");
  }
  Reset();
  if (state.empty()) return;
  Impl& impl = *impl_;
  impl.history = state.poses;
  impl.history_frames = state.frames;
  impl.recent_iou = state.recent_iou;
  impl.need_global = false;
  impl.resumed = true;
}

void Tracker::Reset() {
  impl_->history.clear();
  impl_->history_frames.clear();
  impl_->resumed = false;
  impl_->need_global = true;
}

FrameReport Tracker::Track(const TrackingFrame& frame) {
  Impl& impl = *impl_;
  const auto start = std::chrono::steady_clock::now();
  const auto& cameras = impl.calibration.cameras;
  if (frame.masks.size() != cameras.size()) {
    throw InputError("frame " + std::to_string(frame.frame_index) + ": " +
                     std::to_string(frame.masks.size()) + " masks for " +
                     std::to_string(cameras.size()) + " cameras of the calibration");
  }
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const cv::Mat& mask = frame.masks[i];
    if (mask.empty()) continue;
    const CameraIntrinsics& k = cameras[i].intrinsics;
    if (mask.cols != k.width || mask.rows != k.height || mask.type() != CV_8UC1) {
      throw InputError(
          "frame " + std::to_string(frame.frame_index) + ": mask of " + cameras[i].name + " is " +
          std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
          (mask.type() == CV_8UC1 ? "" : " not 8-bit grey") + ", the calibration says " +
          std::to_string(k.width) + "x" + std::to_string(k.height) + " 8-bit grey");
    }
  }

  FrameReport report;
  report.frame_index = frame.frame_index;
  report.iou.assign(cameras.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<ViewFrame> views;
  views.reserve(cameras.size());
  const internal::ViewOptions view_options = impl.ViewOptions();
  for (std::size_t i = 0; i < cameras.size(); ++i)
    views.emplace_back(frame.masks[i], cameras[i], view_options);
  std::vector<const ViewFrame*> used;
  std::vector<int> used_index;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (views[i].used()) {
      used.push_back(&views[i]);
      used_index.push_back(static_cast<int>(i));
    } else {
      report.left_out.push_back(cameras[i].name + ": " + views[i].why_unused());
    }
  }
  report.views_used = static_cast<int>(used.size());

  const bool has_deadline = impl.options.frame_budget_ms > 0.0;
  const auto deadline =
      start + std::chrono::microseconds(static_cast<long long>(impl.options.frame_budget_ms * 1e3));
  auto finish = [&]() {
    report.milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    report.late = has_deadline && report.milliseconds > impl.options.frame_budget_ms;
    return report;
  };

  if (used.empty()) {
    // Nothing to fit: keep the last pose, and search afresh once views return.
    report.pose = impl.history.empty() ? TPose() : impl.history.back();
    report.lost = true;
    impl.need_global = true;
    return finish();
  }

  // A state resumed from is only worth a local fit while the performer can
  // be near it: a second of frames at most (at 25 fps).
  constexpr std::int64_t kResumedMaxGap = 25;
  if (impl.resumed && !impl.history.empty() && impl.Gap(frame.frame_index) > kResumedMaxGap) {
    impl.need_global = true;
    impl.resumed = false;
  }
  PoseVector pose;
  bool searched = impl.need_global || impl.history.empty();
  if (searched) {
    pose = impl.GlobalSearch(used, has_deadline, deadline, &report.iterations);
    report.recovered = !impl.history.empty();
  } else {
    const PoseVector prediction = impl.Predict(frame.frame_index);
    pose = prediction;
    const int rounds = std::max(1, impl.options.max_iterations / 8);
    const std::vector<SolveStage> stages = {{{}, rounds, 8}};
    const auto result =
        impl.solver.Solve(used, stages, impl.TemporalPrior(prediction, impl.Gap(frame.frame_index)),
                          has_deadline, deadline, &pose);
    report.iterations += result.iterations;
    report.energy = result.cost;
  }

  std::vector<double> overlaps = impl.solver.Overlaps(used, pose);
  // Only when the overlap falls 3 % under the recent best: a good fit is
  // not beaten by a kicked one (measured on the walk: the same poses with
  // restarts on every frame, 229 ms CPU per frame, as with this test, 64 ms).
  if (!searched && Mean(overlaps) < 0.97 * impl.recent_iou) {
    // Local restarts of the legs, which silhouettes tell apart least: hips
    // and knees kicked by 0.6 rad in four patterns, each refitted, the best
    // overlap kept. Measured on the walk: mean joint error 96 -> 17.5 mm
    // (docs/tracking.md).
    const std::vector<SolveStage> refit = {{{}, 2, 6}};
    const int lh = FirstDof(static_cast<int>(Bone::kLeftThigh));
    const int lk = FirstDof(static_cast<int>(Bone::kLeftShank));
    const int rh = FirstDof(static_cast<int>(Bone::kRightThigh));
    const int rk = FirstDof(static_cast<int>(Bone::kRightShank));
    constexpr double kKick = 0.6;
    const std::array<std::array<double, 4>, 4> kicks = {{{kKick, -kKick, -kKick, kKick},
                                                         {-kKick, kKick, kKick, -kKick},
                                                         {kKick, kKick, 0.0, 0.0},
                                                         {0.0, 0.0, kKick, kKick}}};
    for (int k = 0; k < std::min<int>(impl.options.leg_restarts, kicks.size()); ++k) {
      PoseVector trial = pose;
      trial[lh] += kicks[k][0];
      trial[lk] += kicks[k][1];
      trial[rh] += kicks[k][2];
      trial[rk] += kicks[k][3];
      const auto result =
          impl.solver.Solve(used, refit, PosePrior{}, has_deadline, deadline, &trial);
      report.iterations += result.iterations;
      const std::vector<double> trial_overlaps = impl.solver.Overlaps(used, trial);
      if (Mean(trial_overlaps) > Mean(overlaps)) {
        pose = trial;
        overlaps = trial_overlaps;
        report.energy = result.cost;
      }
    }
  }
  // The first fit from another tracker's state: where the state says, or a
  // global search of this frame when the performer is not there.
  constexpr double kResumedFit = 0.9;
  if (impl.resumed && !searched && Mean(overlaps) < kResumedFit * impl.recent_iou) {
    pose = impl.GlobalSearch(used, has_deadline, deadline, &report.iterations);
    overlaps = impl.solver.Overlaps(used, pose);
    searched = true;
    report.recovered = true;
  }
  impl.resumed = false;
  report.searched = searched;
  for (std::size_t i = 0; i < used.size(); ++i) report.iou[used_index[i]] = overlaps[i];
  impl.recent_iou = searched ? Mean(overlaps) : std::max(0.98 * impl.recent_iou, Mean(overlaps));
  report.pose = pose;
  report.lost = Mean(overlaps) < impl.options.lost_iou;
  if (report.lost) {
    impl.need_global = true;
  } else {
    impl.need_global = false;
    // A pose from a global search starts a new history: no velocity across a loss.
    if (searched) {
      impl.history.clear();
      impl.history_frames.clear();
    }
    impl.history.push_back(pose);
    impl.history_frames.push_back(frame.frame_index);
    if (impl.history.size() > 3) {
      impl.history.erase(impl.history.begin());
      impl.history_frames.erase(impl.history_frames.begin());
    }
  }
  return finish();
}

}  // namespace scanimate::tracking
