#pragma once
// The live studio on one machine (docs/live.md): a recorded session played
// at the rig's rate through the real daemons, each its own process, over
// ZeroMQ on loopback:
//
//   acquire daemons (replay://, paced together) --sil--> tracker daemon
//     --pose--> retarget daemon --scan--> this run's recorder
//
// The run writes the daemons' configs (OUT/config/, so `scanimate status
// --config-dir OUT/config` watches it), their logs (OUT/logs/), the
// deformed scan sequence (OUT/scan/: a PLY per frame and one PC2), the
// tracked BVH, a preview video, a contact sheet and report.json; it measures
// the end-to-end latency (a camera frame's capture stamp to its scan frame
// received), the dropped frames and the tracking error against the
// session's ground truth. Library `live`.
//
//   LiveReport report = RunLive(options, &stop);
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace scanimate::live {

// A daemon killed (SIGKILL) during the run and started again at once, as
// systemd's Restart=on-failure would: the chain must carry on.
struct CrashTest {
  std::string daemon;  // "acquire" (the first host's), "tracker" or "retarget"; empty: none
  double at_s = 0;     // seconds after the replay's first frame
};

struct LiveOptions {
  std::filesystem::path program;  // the scanimate executable the daemons run as
  std::filesystem::path session;  // replayed as the cameras (docs/sessions.md)
  std::filesystem::path tracked;  // a `scanimate track` output: shape.json, template_reference.obj
  std::filesystem::path scan;     // the scan to deform (OBJ/PLY)
  std::filesystem::path correspondences;  // its markers (docs/correspondences.md)
  std::filesystem::path out;              // created; must not hold an earlier run
  int hosts = 2;                          // acquire daemons; the cameras are split between them
  // Ports: acquire daemon k publishes on port_base + 2k and answers on
  // port_base + 2k + 1; the tracker on port_base + 10 / + 11; the retarget
  // daemon on port_base + 20 / + 21 (the appliance's defaults at 5550).
  int port_base = 5550;
  double lead_s = 2.0;      // from every daemon being ready to the replay's first frame
  int tracker_threads = 1;  // the tracker daemon's solver threads
  // The tracker's time budget per frame (ms); 0: none. A frame over the
  // budget stops its solve (a poor fit, and a lost track when the machine
  // is loaded); with none, every frame is solved fully and the sets that
  // came meanwhile are skipped (counted as dropped): accuracy first.
  double tracker_budget_ms = 0;
  int retarget_threads = 0;  // the retarget daemon's; 0: chosen by timing (docs/retarget.md)
  // Every frame set tracked and deformed, in order (the daemons'
  // skip_when_behind: false): nothing skipped, and the latency grows while
  // the chain is slower than the rig. Default: live, the newest is taken.
  bool lossless = false;
  bool record_ply = true;  // OUT/scan/NNNNNN.ply per frame (the PC2 is always written)
  bool preview = true;     // OUT/preview.mp4 and OUT/contact_sheet.png
  int preview_camera = 0;
  double startup_timeout_s = 300;  // for the retarget daemon's factorisation, say
  // After the replay's end, how long the run waits for a scan frame before
  // it counts the rest as dropped.
  double drain_s = 10;
  CrashTest crash;
  bool quiet = false;  // no progress line
  bool IsValid(std::string* why) const;
};

struct LiveReport {
  std::int64_t frames = 0;       // frame sets the session holds (what the cameras send)
  std::int64_t scans = 0;        // scan frames received
  std::int64_t dropped = 0;      // frames - scans: skipped, lost or late anywhere in the chain
  bool lossless = false;         // the run's LiveOptions::lossless
  bool in_order = true;          // every scan frame came after the one before it
  double fps = 0;                // scans per second from the first to the last received
  double latency_median_ms = 0;  // capture stamp -> scan received
  double latency_p95_ms = 0;
  double latency_max_ms = 0;
  bool has_ground_truth = false;
  double mpjpe_mm = 0;              // tracked joints against the session's, mean over frames
  double worst_frame_mm = 0;        // the worst frame's mean
  std::int64_t tracked_frames = 0;  // pose messages received
  int scan_vertices = 0;
  int scan_triangles = 0;
  double retarget_startup_s = 0;  // the retarget daemon's reading and factorising
  double wall_s = 0;              // the replay's first frame to the last scan (0: none came)
  int restarts = 0;               // daemons started again (the crash test)
  // The crash test's resume: from the SIGKILL until the restarted daemon
  // published again (an acquire daemon's frames, the tracker's poses, the
  // retarget daemon's scans); negative when it published nothing before
  // the run ended.
  double resume_s = -1;
  // The daemons' last status answers (JSON text; "" when none came).
  std::string tracker_status;
  std::string retarget_status;
  std::vector<std::string> acquire_status;
  std::string preview_codec;  // "" when no preview was written
  std::string preview_note;   // why not, when it was asked for
  std::string ToJson() const;
};

// Runs the chain until the replay has ended and the last scan is in (or
// `stop` turns true), stops the daemons (SIGTERM, bounded), then writes the
// outputs. Throws InputError naming the file or option at fault for bad
// input, and std::runtime_error naming the daemon and its log's last line
// when a daemon exits early or never answers.
LiveReport RunLive(const LiveOptions& options, const std::atomic<bool>* stop = nullptr);

}  // namespace scanimate::live
