#pragma once
// The marker-less tracker (paper section 5.1; DESIGN.md "Data flow"): fits
// the template body (template_body.h) to the N silhouettes of each frame set,
// pose per frame, shape once per performer. Pure library: no sockets, no
// files except shape.json; the offline command (`scanimate track SESSION`)
// and the tracker daemon are thin shells around it (docs/tracking.md).
//
// Threading: one Tracker is used from one thread at a time; it may use
// options.threads worker threads inside Track.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/tracking/skeleton.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::tracking {

// One rig frame: a silhouette per camera of the calibration, in calibration
// order. masks[i] is CV_8UC1 0/255 of camera i's size, or empty when that
// camera delivered nothing for this frame (an incomplete frame set).
struct TrackingFrame {
  std::int64_t frame_index = 0;
  std::vector<cv::Mat> masks;
};

// The performer's shape: the skeleton's bone lengths and the segments'
// girths. TemplateBody(shape.skeleton, shape.girths) is the template fitted
// to this performer (what `scanimate retarget` takes as the template).
struct PerformerShape {
  BodyShape skeleton;
  SegmentGirths girths;
  bool IsValid(std::string* why) const;
};

// shape.json (docs/tracking.md): {"version": 1, "skeleton": {...BodyShape
// fields...}, "girths": {"pelvis": [near_w, near_t, far_w, far_t], ...}}.
// Write goes through a temporary file renamed into place; Read throws
// InputError naming the file and the key at fault.
void WritePerformerShape(const std::filesystem::path& file, const PerformerShape& shape);
PerformerShape ReadPerformerShape(const std::filesystem::path& file);

struct TrackerOptions {
  // Solver iterations per frame (over all stages of the hierarchical start).
  int max_iterations = 30;
  // Live: the time a frame may take (ms); a frame over it is reported late
  // and its best pose so far is kept. 0: no budget (offline).
  double frame_budget_ms = 0.0;
  // Tracking is lost when the mean IoU of the used views falls below this;
  // the next frame is then re-initialised from a global search.
  double lost_iou = 0.5;
  // A view is left out of a frame when its silhouette covers less than
  // min_view_coverage or more than max_view_coverage of the image.
  double min_view_coverage = 0.0005;
  double max_view_coverage = 0.6;
  // Threads for the per-view work inside Track (OpenMP: rasterising the
  // model, matching contours, filling the residuals of the views).
  int threads = 1;
  // Tracking: when a frame's overlap falls 3 % under the recent best, this
  // many restarts of the legs from kicked hips and knees (0..4), the best
  // overlap kept; 0 is far less accurate on a walk (docs/tracking.md).
  int leg_restarts = 4;
  bool IsValid(std::string* why) const;
};

// What tracking one frame gave: one line of report.csv.
struct FrameReport {
  std::int64_t frame_index = 0;
  PoseVector pose = PoseVector::Zero();
  double energy = 0.0;      // final cost
  std::vector<double> iou;  // per camera; NaN for a view not used
  int views_used = 0;
  std::vector<std::string> left_out;  // "cam3: empty silhouette", ...
  int iterations = 0;
  double milliseconds = 0.0;
  bool lost = false;       // the fit failed the lost_iou test
  bool recovered = false;  // re-initialised by a global search this frame
  bool late = false;       // over frame_budget_ms
  bool searched = false;   // fitted by a global search (the first frame too)
};

// What a tracker knows of the recent frames, for another tracker to go on
// from (a restarted tracker daemon, docs/track.md "Resuming"): the last good
// poses, oldest first, with their frame indices and the overlap they
// fitted with. Empty after a loss and before the first frame.
struct TrackerState {
  std::vector<std::int64_t> frames;
  std::vector<PoseVector> poses;
  double recent_iou = 0.0;
  bool empty() const { return poses.empty(); }
};

class Tracker {
 public:
  // Throws InputError when the options or the shape are invalid or the
  // calibration has no cameras.
  Tracker(const Calibration& calibration, const PerformerShape& shape,
          const TrackerOptions& options = {});
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;

  const TemplateBody& body() const;  // the template of the performer's shape
  const Calibration& calibration() const;

  // Fits the pose to one frame set, starting from the prediction of the
  // previous frames (the first frame, and the frame after a loss, start from
  // a global search). Throws InputError when frame.masks.size() differs
  // from the calibration's camera count or a mask's size from its camera's.
  FrameReport Track(const TrackingFrame& frame);

  // Forgets the previous frames: the next Track starts from a global search.
  void Reset();

  // The recent frames (empty when the next Track would search globally).
  TrackerState State() const;
  // Goes on from another tracker's State(): the next Track predicts from it
  // and fits locally, as for the frame after those poses; when that fit
  // overlaps under 0.9 of state.recent_iou (the performer is not where the
  // state says), or that frame comes more than 25 frames after the state's
  // last, the frame is fitted by a global search instead. An empty state is
  // a Reset(). Throws InputError for frames and poses of
  // different counts, frames not ascending, or a non-finite pose.
  void Resume(const TrackerState& state);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Fits the performer's shape (bone lengths and girths) from frame sets:
// from the first frames when they show a rest pose (A or T, detected),
// otherwise from poses spread over the given frames (a few seconds of any
// motion). `initial`: the starting shape (e.g. PerformerShape{} scaled to a
// guessed height). Throws InputError when no frame has enough usable views.
PerformerShape FitPerformerShape(const Calibration& calibration,
                                 const std::vector<TrackingFrame>& frames,
                                 const PerformerShape& initial = {});

}  // namespace scanimate::tracking
