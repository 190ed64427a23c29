#pragma once
// Frame-set assembly: groups the per-camera frame streams of a rig into frame
// sets, one frame per camera per rig exposure, by timestamp (never by the
// cameras' own frame numbers, which free-running cameras start anywhere).
//
// Grouping time base g:
//  - kDeviceTimestamps: the cameras share one clock (PTP or a hardware
//    trigger counter): g is the device timestamp.
//  - kHostTimestamps: free-running camera clocks: g is the camera's device
//    timestamp mapped into host time by its online ClockModel (the host
//    timestamp's jitter averaged out), or the raw host timestamp until that
//    camera's model has converged.
// Sets sit on a grid g(n) = phase + n·period, anchored on the first frames
// (circular mean of their phases) and then tracked by a phase-locked loop on
// the emitted sets, so slow drift between the rig and the g clock is
// followed. A frame joins the nearest grid slot; it is rejected (off grid)
// when it lies farther than the tolerance from it (frames timed by a raw host
// timestamp are only held to the nearest slot: their jitter is not the rig's).
//
// Guarantees: at most one frame per camera per set (a second frame of a
// camera for a slot keeps whichever lies closer to the slot and counts the
// other as a duplicate); sets are emitted in grid order, each once; a frame
// for a slot already emitted (or skipped) is counted late and dropped. A set
// is emitted when it is complete, or when its deadline (nominal host time +
// deadline_periods) has passed, flagged with the cameras it lacks.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scanimate/core/session.h"
#include "scanimate/sync/clock_model.h"

namespace scanimate::sync {

struct SyncOptions {
  enum class Mode { kDeviceTimestamps, kHostTimestamps };
  Mode mode = Mode::kHostTimestamps;  // see the file comment
  double fps = 25;                    // nominal rig frame rate
  int num_cameras = 8;
  // A frame farther than this fraction of the period from its slot is
  // rejected as off grid. In (0, 0.5).
  double tolerance_fraction = 0.25;
  // How long after a set's nominal host time to wait for missing cameras,
  // in periods. > 0.
  double deadline_periods = 2;
  // Grid tracking gains per emitted set: phase (0, 1] and period
  // (phase_gain^2 / 4: critically damped).
  double phase_gain = 0.1;
  // Frames buffered to anchor the grid (at least one per camera is best);
  // the grid is anchored earlier when the first buffered frame's deadline
  // passes. 0: num_cameras.
  int anchor_frames = 0;
  ClockModelOptions clock;  // per camera (kHostTimestamps) or shared (kDeviceTimestamps)

  bool IsValid(std::string* why) const;
};

struct FrameSetMember {
  int camera = 0;                // 0 .. num_cameras - 1
  FrameStamp stamp;              // its frame_index is carried, never used for grouping
  std::uint64_t payload_id = 0;  // the caller's handle on the frame's data
};

struct FrameSet {
  std::int64_t sequence = 0;         // the grid slot: 0 for the first, gaps where no frame came
  std::int64_t nominal_host_ns = 0;  // the slot's time on the host clock
  std::vector<std::optional<FrameSetMember>> members;  // num_cameras entries, by camera
  std::vector<int> missing;                            // cameras without a frame, ascending
  bool complete = false;                               // missing is empty
};

struct SyncStatistics {
  std::int64_t frames_pushed = 0;
  std::int64_t frames_assigned = 0;  // emitted as members of sets
  std::int64_t sets_emitted = 0;
  std::int64_t complete_sets = 0;
  std::int64_t incomplete_sets = 0;   // emitted at their deadline (or by Flush)
  std::int64_t empty_slots = 0;       // grid slots skipped without any frame
  std::int64_t late_frames = 0;       // their slot was already emitted
  std::int64_t duplicate_frames = 0;  // a second frame of a camera for one slot
  std::int64_t off_grid_frames = 0;   // farther than the tolerance from any slot
  std::int64_t clock_outliers = 0;    // pairs the clock models rejected
  double period_ns = 0;               // the tracked grid period
};

class FrameSetAssembler {
 public:
  // Throws InputError naming the option when options are invalid.
  explicit FrameSetAssembler(const SyncOptions& options);
  ~FrameSetAssembler();
  FrameSetAssembler(FrameSetAssembler&&) noexcept;
  FrameSetAssembler& operator=(FrameSetAssembler&&) noexcept;

  // One camera frame, at host time now_host_ns (its arrival). Throws
  // InputError when the camera number is out of range.
  void Push(const FrameSetMember& member, std::int64_t now_host_ns);
  // Sets that are complete or past their deadline at now_host_ns, in order.
  std::vector<FrameSet> Poll(std::int64_t now_host_ns);
  // Every set still open (end of stream), in order, incomplete ones flagged.
  std::vector<FrameSet> Flush();

  SyncStatistics statistics() const;
  const SyncOptions& options() const;
  // The clock model of a camera (kHostTimestamps) or the shared one
  // (kDeviceTimestamps: any camera gives it).
  const ClockModel& clock(int camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::sync
