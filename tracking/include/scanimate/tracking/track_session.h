#pragma once
// Offline tracking of a recorded session (what `scanimate track SESSION
// --out DIR` runs; docs/track.md): the session's silhouettes (its masks, or
// extracted from its frames and background plates by the acquire daemon's
// extractor) become frame sets, the performer's shape is fitted (or read),
// every frame is tracked (tracker.h), and the motion is written in the
// formats the other tools read. Library `track_session` (core, tracking,
// acquisition): the tracker itself stays free of sessions and extractors.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanimate/core/camera.h"
#include "scanimate/core/session.h"
#include "scanimate/tracking/skeleton.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {

// The files RunTrackSession writes into the output folder.
inline constexpr const char* kTrackOutputFiles[] = {
    "poses.csv",
    "joints.csv",
    "template_reference.obj",
    "template_labels.json",
    "template_poses.pc2",
    "tracked.bvh",
    "report.csv",
    "shape.json",
};

// A session's frame sets as the tracker takes them: the calibration (only
// the chosen cameras, in calibration order) and, per rig frame, a
// silhouette per chosen camera (empty where the camera delivered nothing).
class SessionFrames {
 public:
  // Reads the session and its calibration. Throws InputError naming the
  // calibration file when it is malformed, when its camera count differs
  // from the session's, when a camera is not one of the session's or its
  // image size is not the session's; naming `cameras_option` when a chosen
  // camera is not in the calibration. `cameras`: names to keep (empty:
  // all).
  SessionFrames(const std::filesystem::path& session, const std::vector<std::string>& cameras = {},
                const std::string& cameras_option = "--cameras");
  ~SessionFrames();
  SessionFrames(SessionFrames&&) noexcept;
  SessionFrames& operator=(SessionFrames&&) noexcept;

  const SessionReader& session() const;
  const Calibration& calibration() const;  // the chosen cameras
  // Every rig frame from the first to the last any chosen camera delivered,
  // in order (gaps included: they become frames with empty masks).
  const std::vector<std::int64_t>& frame_indices() const;
  // True when the silhouettes are extracted from frames and plates (the
  // session has no masks).
  bool extracts_silhouettes() const;

  // The frame set of frame_indices()[k]. Throws InputError naming the image
  // file when a listed frame cannot be read.
  TrackingFrame Frame(std::size_t k);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct TrackSessionJob {
  std::filesystem::path session;
  std::filesystem::path output_folder;
  std::filesystem::path shape_file;  // empty: fit the shape from the session
  std::vector<std::string> cameras;  // empty: every camera of the session
  TrackerOptions tracker;
  // The pose template_reference.obj stands in (the scan's rest pose, for
  // `scanimate retarget`), e.g. TPose(); empty: APose(45), the scans'
  // default. (Optional so that a default job calls no library code: the
  // command line builds one without linking the tracker.)
  std::optional<PoseVector> rest_pose;
  // Frame sets (from the start) the shape is fitted on when there is no
  // shape file: about 3 s at 25 fps.
  int shape_frames = 75;
  std::int64_t max_frames = 0;  // track at most this many frames from the start; 0: all
  bool overwrite = false;       // replace earlier output in output_folder
  bool show_progress = true;    // progress on standard error
  // Checked before each frame (a SIGTERM handler sets it): the run stops,
  // removes its staging folder and throws TrackSessionStopped. May be null.
  const std::atomic<bool>* stop = nullptr;

  bool IsValid(std::string* why) const;
};

class TrackSessionStopped : public std::runtime_error {
 public:
  TrackSessionStopped();
};

// Joint position error against the session's groundtruth/joints.csv (the 16
// joints; millimetres).
struct JointErrorSummary {
  std::int64_t frames = 0;       // frames compared
  double mean_mm = 0;            // mean over frames and joints (MPJPE)
  double worst_frame_mm = 0;     // the largest per-frame mean
  std::int64_t worst_frame = 0;  // its frame index
  double worst_joint_mm = 0;     // the largest single joint error of any frame
};

struct TrackSessionResult {
  std::int64_t frames = 0;
  std::int64_t lost = 0, recovered = 0, late = 0;
  std::int64_t incomplete_frames = 0;  // frame sets missing a camera's frame
  double min_iou = 1;                  // lowest IoU of any used view of any frame
  double mean_iou = 0;                 // over the used views of every frame
  double tracking_seconds = 0;         // wall time inside Tracker::Track
  double tracking_cpu_seconds = 0;     // process CPU time inside Tracker::Track
  double total_seconds = 0;            // the whole run, reading and writing included
  bool shape_fitted = false;           // false: read from shape_file
  PerformerShape shape;
  std::optional<JointErrorSummary> joint_error;  // with ground truth in the session
  std::vector<FrameReport> reports;
  std::vector<std::filesystem::path> outputs;  // the files written
};

// Validate first, create last: the job, the session, the calibration, the
// shape file and the output folder (core/output_location.h) are checked
// before anything is created. The files (kTrackOutputFiles) are written into
// a hidden staging folder inside output_folder and moved into place when
// every frame is done; on failure the staging folder goes, and so does
// output_folder if this run created it. Without `overwrite`, earlier output
// in the folder is an error.
TrackSessionResult RunTrackSession(const TrackSessionJob& job);

// Joint error of tracked poses against a ground-truth joints table (columns
// JointTableColumns()): rows matched by frame_index; frames without a row
// are left out. `skeleton`: the tracked performer's.
JointErrorSummary CompareJoints(const GroundTruthTable& truth, const Skeleton& skeleton,
                                const std::vector<FrameReport>& reports);

}  // namespace scanimate::tracking
