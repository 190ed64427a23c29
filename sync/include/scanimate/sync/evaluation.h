#pragma once
// Scoring assembled frame sets against ground truth (simulated sessions,
// benchmarks): the frame_index of every FrameStamp is the rig frame number.
#include <cstdint>
#include <vector>

#include "scanimate/sync/frame_sets.h"

namespace scanimate::sync {

struct SyncScore {
  std::int64_t sets = 0;                 // emitted
  std::int64_t complete_rig_frames = 0;  // rig frames every camera delivered
  std::int64_t correct_complete = 0;     // ... emitted as one complete set of exactly those frames
  // Members whose frame_index differs from their set's majority, plus frames
  // emitted twice: each is a frame in the wrong set.
  std::int64_t wrong = 0;
  std::int64_t incomplete_sets = 0;
  // Incomplete sets whose missing list is exactly the cameras that did not
  // deliver that rig frame.
  std::int64_t incomplete_flagged = 0;
  // Delivered frames that are in no set (rejected as late, duplicate or off grid).
  std::int64_t unassigned = 0;
  // Sets holding two frames of one camera (impossible by construction; checked).
  std::int64_t double_camera_sets = 0;
  double correct_pct() const {
    return complete_rig_frames ? 100.0 * correct_complete / complete_rig_frames : 100.0;
  }
};

// delivered[camera][frame_index]: whether that camera delivered that rig
// frame (num_cameras rows of equal length).
SyncScore ScoreFrameSets(const std::vector<FrameSet>& sets,
                         const std::vector<std::vector<bool>>& delivered);

}  // namespace scanimate::sync
