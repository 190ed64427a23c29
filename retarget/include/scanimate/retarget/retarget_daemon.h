#pragma once
// The retarget daemon's logic (DESIGN.md "Data flow"; docs/retargetd.md): it
// subscribes to the tracker's `pose` messages (the posed template's vertices,
// float32), deforms the configured scan with the retarget core
// (retargeter.h, factorised once when the daemon is built) and publishes a
// `scan` message per pose (the deformed scan's vertices, float32, with the
// source frame's stamp). Optionally it records the scan frames (a PLY per
// frame and/or one PC2). Status on a control socket (a ROUTER answering REQ
// clients). `scanimate retarget --config retarget.yaml` is a thin main around
// RetargetDaemon. Library `retarget_daemon` (core, net, retarget): the
// retarget core itself links no sockets.
//
//   RetargetDaemon daemon(ReadRetargetDaemonConfig("retarget.yaml"));
//   daemon.Run(stop_flag, on_ready, on_alive);
//
// One message's fault never ends the daemon: a pose that does not decode,
// carries no vertices or the wrong number of them is counted and dropped; a
// frame the retargeter or the recorder throws on is counted too. Live, the
// daemon never falls behind: when several poses are waiting it deforms the
// newest and counts the others as skipped (skip_when_behind: false deforms
// every pose, in order).
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "scanimate/net/secure_socket.h"
#include "scanimate/retarget/retargeter.h"

namespace scanimate::retarget {

struct RetargetDaemonConfig {
  std::filesystem::path source;    // the file it was read from (for messages)
  std::string name = "retargetd";  // sender name of the scan messages
  // The trackers' PUB endpoints of `pose` messages (connected).
  std::vector<std::string> subscribe = {"tcp://127.0.0.1:5560"};
  std::string publish = "tcp://127.0.0.1:5570";  // PUB endpoint of `scan` messages (bound)
  std::string control = "tcp://127.0.0.1:5571";  // control endpoint answering "status" (bound)
  // CURVE: server_public_key_file is the tracker's key (for the
  // subscriptions), secret_key_file and authorised_keys_folder this daemon's
  // own sockets'.
  net::SecurityOptions security;
  // The template in its rest pose, with the connectivity of the tracker's
  // posed vertices (a `scanimate track` output's template_reference.obj).
  std::filesystem::path template_reference;
  std::filesystem::path target;           // the scan to deform (OBJ/PLY)
  std::filesystem::path correspondences;  // marker pairs (docs/correspondences.md)
  std::string scan_id;                    // in each scan message; default: target's file name
  RetargetOptions retarget;               // num_threads 0: all cores
  // Recording (empty folder: none): NNNNNN.ply per frame (the source frame
  // index) and/or animation.pc2 + rest.obj, written so that no file under its
  // final name is ever half-written.
  std::filesystem::path record_folder;
  bool record_ply = false;
  bool record_pc2 = false;
  bool skip_when_behind = true;  // false: every pose is deformed, in order
  double watchdog_interval_s = 5.0;
};

// Reads retarget.yaml (docs/retargetd.md). Throws InputError "FILE:LINE:
// KEY: what" naming the key for anything missing, unknown or out of range.
// The meshes and correspondences are read when the daemon is built.
RetargetDaemonConfig ReadRetargetDaemonConfig(const std::filesystem::path& file);

// Median and 95th percentile of recent per-frame latencies, milliseconds.
struct LatencySummary {
  double median_ms = 0;
  double p95_ms = 0;
  int samples = 0;  // 0: none yet (median and p95 then 0)
};

struct RetargetDaemonStatus {
  std::string state = "waiting";  // "waiting" (Run not started), "running", "stopped"
  double startup_s = 0;           // reading the inputs and factorising (the constructor)
  double fps = 0;                 // scans published per second, recent
  LatencySummary latency;         // receiving the pose -> publishing its scan, recent
  // The source frame's capture time (its stamp's host_timestamp_ns, the
  // capture host's CLOCK_REALTIME) -> publishing its scan, recent. Needs the
  // capture hosts' clocks in step with this one's (the same machine, NTP or
  // PTP); samples outside 0..60 s are left out.
  LatencySummary capture_latency;
  double deform_ms = 0;                // the retargeter alone, the last frame
  std::int64_t frames_in = 0;          // pose messages decoded with the right vertex count
  std::int64_t frames_out = 0;         // scan messages published
  std::int64_t skipped = 0;            // left undeformed because newer poses were waiting
  std::int64_t dropped = 0;            // not decodable, no or wrong vertices, or the frame failed
  std::int64_t recorded = 0;           // frames written to the recording
  std::int64_t last_frame_index = -1;  // source frame index of the last scan published
  std::string last_error;              // the most recent dropped message's or frame's reason
  int scan_vertices = 0;
  int scan_triangles = 0;
  int template_vertices = 0;
};

class RetargetDaemon {
 public:
  // Reads the template reference, the target and the correspondences,
  // factorises (RetargetSetupSummary), binds the publish and control
  // sockets and connects the subscriptions; the recording folder is created
  // here. Throws InputError naming the file or endpoint at fault.
  explicit RetargetDaemon(const RetargetDaemonConfig& config);
  ~RetargetDaemon();
  RetargetDaemon(const RetargetDaemon&) = delete;
  RetargetDaemon& operator=(const RetargetDaemon&) = delete;

  // The bound endpoints (with the port the system chose for "tcp://...:*").
  std::string publish_endpoint() const;
  std::string control_endpoint() const;
  const RetargetSetupSummary& setup_summary() const;

  // Receives, deforms and publishes until `stop` becomes true, all on this
  // thread; then completes the recording (the PC2 is moved into place) and
  // returns. on_ready runs once the loop starts, on_alive every watchdog
  // interval while it turns.
  void Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready = {},
           const std::function<void()>& on_alive = {});

  RetargetDaemonStatus Status() const;
  // The control socket's answer to "status": JSON (docs/retargetd.md).
  std::string StatusJson() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::retarget
