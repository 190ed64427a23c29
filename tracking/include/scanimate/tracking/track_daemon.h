#pragma once
// The tracker daemon's logic (DESIGN.md "Data flow"; docs/track.md): it
// subscribes to the acquire daemons' `sil` messages, assembles frame sets by
// timestamp (sync/frame_sets.h), tracks each set (tracker.h) within a time
// budget and publishes a `pose` message per set (the 39 parameters and the
// posed template's vertices, float32). Status on a control socket (a ROUTER
// answering REQ clients). `scanimate track --config track.yaml` is a thin
// main around TrackDaemon. Library `track_daemon` (core, net, sync,
// tracking): the tracker itself links no sockets.
//
//   TrackDaemon daemon(ReadTrackDaemonConfig("track.yaml"));
//   daemon.Run(stop_flag, on_ready, on_alive);
//
// One message's or one camera's fault never ends the daemon: a message that
// does not decode, names a camera outside the calibration or carries a mask
// of the wrong size is counted and dropped; a frame the tracker throws on
// is counted as lost.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "scanimate/net/secure_socket.h"
#include "scanimate/sync/frame_sets.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {

struct TrackDaemonConfig {
  std::filesystem::path source;  // the file it was read from (for messages)
  std::string name = "tracker";  // sender name of the pose messages
  // The acquire daemons' PUB endpoints of `sil` messages (connected).
  std::vector<std::string> subscribe = {"tcp://127.0.0.1:5550"};
  std::string publish = "tcp://127.0.0.1:5560";  // PUB endpoint of `pose` messages (bound)
  std::string control = "tcp://127.0.0.1:5561";  // control endpoint answering "status" (bound)
  // CURVE: server_public_key_file is the acquire daemons' key (for the
  // subscriptions), secret_key_file and authorised_keys_folder this daemon's
  // own sockets'.
  net::SecurityOptions security;
  std::filesystem::path calibration;  // the rig's calibration.yaml (required)
  std::filesystem::path shape;        // shape.json; empty: fitted from the first shape_frames sets
  int shape_frames = 25;
  bool send_vertices = true;  // posed template vertices in each pose message
  // Live: of the frame sets waiting, the newest is tracked and the older ones
  // skipped. false: every set is tracked in order (a recording, a test),
  // falling behind the rig when the tracker is slower than it.
  bool skip_when_behind = true;
  sync::SyncOptions sync;  // num_cameras comes from the calibration
  TrackerOptions tracker;  // frame_budget_ms defaults to one period (40 ms at 25 fps)
  double watchdog_interval_s = 5.0;
  // The tracker's recent poses, rewritten after every tracked frame; a
  // restarted daemon goes on from them instead of a global search when they
  // are at most kResumeWithinSeconds old (docs/track.md "Resuming"). Empty:
  // none.
  std::filesystem::path state_file;
  static constexpr double kResumeWithinSeconds = 5.0;
};

// Reads track.yaml (docs/track.md). Throws InputError "FILE:LINE: KEY: what"
// naming the key for anything missing, unknown or out of range, and naming
// the calibration or shape file when it does not read.
TrackDaemonConfig ReadTrackDaemonConfig(const std::filesystem::path& file);

// "a, b" of the endpoints (for log lines).
std::string JoinEndpoints(const std::vector<std::string>& endpoints);

struct TrackDaemonStatus {
  std::string state = "waiting";  // "waiting" (Run not started), "fitting_shape", "tracking"
  double fps = 0;                 // poses published per second, recent
  double latency_ms = 0;          // host time from the set's newest silhouette to its pose, recent
  double mean_iou = 0;            // of the used views, the last frame
  double min_iou = 0;             // lowest used view, the last frame
  int views_used = 0;             // the last frame
  std::int64_t messages = 0;      // `sil` messages decoded
  std::int64_t dropped_messages = 0;  // not decodable, unknown camera, wrong mask size
  std::int64_t frame_sets = 0;        // emitted by the assembler
  std::int64_t incomplete_sets = 0;   // of them, missing a camera
  std::int64_t skipped_sets = 0;      // left untracked because newer ones were waiting
  std::int64_t published = 0;         // pose messages sent
  std::int64_t lost_frames = 0;       // tracking lost (or the tracker failed) on that frame
  std::int64_t recovered = 0;         // re-initialised by a global search
  std::int64_t late_frames = 0;       // over the frame budget
  std::string last_error;             // the most recent dropped message's or frame's reason
  // What became of state_file at start: "resumed from FILE: frame N, S s
  // old", or why not ("missing", "12.0 s old", "corrupt (...)"); empty
  // without one.
  std::string resume;
};

class TrackDaemon {
 public:
  // Reads the calibration (and shape), binds the publish and control
  // sockets and connects the subscriptions. Throws InputError naming the
  // file or endpoint at fault.
  explicit TrackDaemon(const TrackDaemonConfig& config);
  ~TrackDaemon();
  TrackDaemon(const TrackDaemon&) = delete;
  TrackDaemon& operator=(const TrackDaemon&) = delete;

  // The bound endpoints (with the port the system chose for "tcp://...:*").
  std::string publish_endpoint() const;
  std::string control_endpoint() const;

  // Receives, tracks and publishes until `stop` becomes true, all on this
  // thread. on_ready runs once the sockets are up, on_alive every watchdog
  // interval while the loop turns.
  void Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready = {},
           const std::function<void()>& on_alive = {});

  TrackDaemonStatus Status() const;
  // The control socket's answer to "status": JSON (docs/track.md).
  std::string StatusJson() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::tracking
