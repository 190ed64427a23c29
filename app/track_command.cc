// scanimate track: the tracker (docs/track.md). Offline, `track SESSION --out
// DIR` tracks a recorded session (tracking/track_session.h); live, `track
// --config track.yaml` is the tracker daemon (tracking/track_daemon.h): `sil`
// messages in, `pose` messages out, status on its control socket, SIGTERM
// stops it, systemd's READY and WATCHDOG notifications. Its options:
// track_options.cc.
#include <signal.h>
#include <systemd/sd-daemon.h>

#include <atomic>
#include <cstring>
#include <memory>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/tracking/track_daemon.h"
#include "scanimate/tracking/track_session.h"

namespace scanimate::app {
namespace {

// Set by SIGTERM/SIGINT (a handler may only set a flag): the offline run
// stops before its next frame and leaves nothing; the daemon stops cleanly.
std::atomic<bool> track_stop{false};
volatile sig_atomic_t track_stop_signal = 0;

void RequestTrackStop(int signal_number) {
  track_stop_signal = signal_number;
  track_stop.store(true);
}

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = RequestTrackStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

int RunOffline(const TrackCommandOptions& o) {
  tracking::TrackSessionJob job = o.job;
  if (job.session.empty()) throw InputError("track: give a SESSION (or --config track.yaml)");
  if (job.output_folder.empty()) throw InputError("track: --out is required with a SESSION");
  CheckOutputLocation(job.output_folder, "--out");
  job.rest_pose = o.rest_pose == RestPoseChoice::kA ? tracking::APose(45.0) : tracking::TPose();
  job.show_progress = !o.quiet;
  InstallStopHandlers();
  job.stop = &track_stop;

  tracking::TrackSessionResult result;
  try {
    result = tracking::RunTrackSession(job);
  } catch (const tracking::TrackSessionStopped& e) {
    const int signal_number = track_stop_signal;
    spdlog::error("track: {} ({}); {}", signal_number == SIGINT ? "interrupted" : "terminated",
                  strsignal(signal_number), e.what());
    return 128 + signal_number;
  }
  spdlog::info(
      "track: shape {} ({:.3f} m tall)",
      result.shape_fitted ? "fitted from the session" : "read from " + job.shape_file.string(),
      result.shape.skeleton.Height());
  const double fps = result.tracking_seconds > 0 ? result.frames / result.tracking_seconds : 0.0;
  spdlog::info(
      "track: {} frames ({} incomplete), {} lost, {} recovered; IoU mean {:.3f}, min {:.3f}; "
      "{:.1f} frames/s tracking, {:.1f} s in all",
      result.frames, result.incomplete_frames, result.lost, result.recovered, result.mean_iou,
      result.min_iou, fps, result.total_seconds);
  if (result.joint_error) {
    const tracking::JointErrorSummary& e = *result.joint_error;
    spdlog::info(
        "track: joint error against the ground truth: mean {:.1f} mm, worst frame {:.1f} mm "
        "(frame {}), worst joint {:.1f} mm, over {} frames",
        e.mean_mm, e.worst_frame_mm, e.worst_frame, e.worst_joint_mm, e.frames);
  }
  spdlog::info("track: wrote {} files to {}", result.outputs.size(), job.output_folder.string());
  return kExitOk;
}

int RunDaemon(const std::filesystem::path& config_file) {
  const tracking::TrackDaemonConfig config = tracking::ReadTrackDaemonConfig(config_file);
  tracking::TrackDaemon daemon(config);
  InstallStopHandlers();
  if (const std::string resume = daemon.Status().resume; !resume.empty())
    spdlog::info("track: {}", resume);
  spdlog::info("track: subscribed to {}; publishing on {}, control on {}",
               tracking::JoinEndpoints(config.subscribe), daemon.publish_endpoint(),
               daemon.control_endpoint());
  daemon.Run(
      track_stop,
      [] {
        sd_notify(0, "READY=1\nSTATUS=tracking");
        spdlog::info("track: tracking");
      },
      [&daemon] {
        sd_notify(0, "WATCHDOG=1");
        const tracking::TrackDaemonStatus s = daemon.Status();
        spdlog::debug("track: {:.1f} fps, latency {:.1f} ms, IoU {:.3f}, {} lost frames", s.fps,
                      s.latency_ms, s.mean_iou, s.lost_frames);
      });
  sd_notify(0, "STOPPING=1");
  const tracking::TrackDaemonStatus s = daemon.Status();
  spdlog::info("track: {} poses published from {} frame sets ({} incomplete), {} lost, {} late",
               s.published, s.frame_sets, s.incomplete_sets, s.lost_frames, s.late_frames);
  spdlog::info("track: stopped");
  return kExitOk;
}

}  // namespace

int RunTrack(const TrackCommandOptions& o) {
  if (!o.config.empty()) {
    if (!o.job.session.empty() || !o.job.output_folder.empty())
      throw InputError("track: --config runs the daemon; give either it or SESSION --out DIR");
    return RunDaemon(o.config);
  }
  return RunOffline(o);
}

}  // namespace scanimate::app
