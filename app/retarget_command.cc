// scanimate retarget: transfer a template motion onto a scan. Offline,
// `retarget --template-ref ... --out DIR` (retarget/offline.h); live,
// `retarget --config retarget.yaml` is the retarget daemon
// (retarget/retarget_daemon.h): `pose` messages in, `scan` messages out,
// status on its control socket, SIGTERM stops it, systemd's READY and
// WATCHDOG notifications. Its options: retarget_options.cc.
#include <systemd/sd-daemon.h>

#include <atomic>
#include <cstring>
#include <memory>

#include <signal.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/retarget/offline.h"
#include "scanimate/retarget/retarget_daemon.h"

namespace scanimate::app {
namespace {

// Set by SIGTERM/SIGINT: the job stops before its next frame and removes its
// staging folder (a handler may only set a flag).
std::atomic<bool> retarget_stop{false};
volatile sig_atomic_t retarget_stop_signal = 0;

void RequestRetargetStop(int signal_number) {
  retarget_stop_signal = signal_number;
  retarget_stop.store(true);
}

void InstallRetargetStopHandlers() {
  struct sigaction action {};
  action.sa_handler = RequestRetargetStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

int RunRetargetDaemon(const std::filesystem::path& config_file) {
  const retarget::RetargetDaemonConfig config = retarget::ReadRetargetDaemonConfig(config_file);
  InstallRetargetStopHandlers();
  spdlog::info("retarget: reading {} and factorising", config.target.string());
  retarget::RetargetDaemon daemon(config);
  const retarget::RetargetSetupSummary& setup = daemon.setup_summary();
  if (!setup.warnings.empty()) spdlog::warn("target mesh: {}", setup.warnings);
  spdlog::info(
      "retarget: target {} vertices, {} triangles, {} markers; factorisation {}; "
      "start-up {:.2f} s",
      setup.target_vertices, setup.target_triangles, setup.markers,
      setup.setup_from_cache ? std::string("read from the set-up cache")
                             : fmt::format("{:.2f} s", setup.factor_seconds),
      daemon.Status().startup_s);
  if (setup.fixed_components > 0)
    spdlog::info("retarget: {} target component(s) kept at rest ({} vertices)",
                 setup.fixed_components, setup.fixed_vertices);
  if (!setup.frame_strategy.empty())
    spdlog::info("retarget: per frame: {} ({})", setup.frame_strategy, setup.frame_strategy_reason);
  if (!setup.setup_cache_note.empty())
    spdlog::info("retarget: set-up cache {}", setup.setup_cache_note);
  std::string subscribed;
  for (const std::string& endpoint : config.subscribe)
    subscribed += (subscribed.empty() ? "" : ", ") + endpoint;
  spdlog::info("retarget: subscribed to {}; publishing on {}, control on {}", subscribed,
               daemon.publish_endpoint(), daemon.control_endpoint());
  daemon.Run(
      retarget_stop,
      [] {
        sd_notify(0, "READY=1\nSTATUS=retargeting");
        spdlog::info("retarget: running");
      },
      [&daemon] {
        sd_notify(0, "WATCHDOG=1");
        const retarget::RetargetDaemonStatus s = daemon.Status();
        spdlog::debug("retarget: {:.1f} fps, latency median {:.1f} ms, p95 {:.1f} ms, {} dropped",
                      s.fps, s.latency.median_ms, s.latency.p95_ms, s.dropped);
      });
  sd_notify(0, "STOPPING=1");
  const retarget::RetargetDaemonStatus s = daemon.Status();
  spdlog::info(
      "retarget: {} scans published from {} poses ({} skipped), {} dropped, {} frames recorded; "
      "latency median {:.1f} ms, p95 {:.1f} ms",
      s.frames_out, s.frames_in, s.skipped, s.dropped, s.recorded, s.latency.median_ms,
      s.latency.p95_ms);
  spdlog::info("retarget: stopped");
  return kExitOk;
}

}  // namespace

int RunRetarget(const RetargetCommandOptions& o) {
  retarget::OfflineRetargetJob job = o.job;
  if (!o.config.empty()) {
    if (!job.template_reference.empty() || !job.template_poses.empty() || !job.target.empty() ||
        !job.correspondences.empty() || !job.output_folder.empty()) {
      throw InputError(
          "retarget: --config runs the daemon (its inputs are in the config); give either it or "
          "--template-ref, --template-poses, --target, --correspondences and --out");
    }
    return RunRetargetDaemon(o.config);
  }
  for (const auto& [value, name] :
       {std::pair{&job.template_reference, "--template-ref"},
        std::pair{&job.template_poses, "--template-poses"}, std::pair{&job.target, "--target"},
        std::pair{&job.correspondences, "--correspondences"},
        std::pair{&job.output_folder, "--out"}}) {
    if (value->empty())
      throw InputError(std::string("retarget: ") + name +
                       " is required (or --config retarget.yaml for the daemon)");
  }
  std::string why;
  if (!job.options.IsValid(&why)) throw InputError("retarget options: " + why);
  CheckOutputLocation(job.output_folder, "--out");
  job.show_progress = !o.quiet;
  InstallRetargetStopHandlers();
  job.stop = &retarget_stop;

  retarget::OfflineRetargetResult result;
  try {
    result = RunOfflineRetarget(job);
  } catch (const retarget::OfflineRetargetStopped& e) {
    const int signal_number = retarget_stop_signal;
    spdlog::error("retarget: {} ({}); {}", signal_number == SIGINT ? "interrupted" : "terminated",
                  strsignal(signal_number), e.what());
    return 128 + signal_number;
  }
  const auto& setup = result.setup;
  if (!setup.warnings.empty()) spdlog::warn("target mesh: {}", setup.warnings);
  spdlog::info(
      "target: {} vertices, {} triangles; {} markers; {} ordering (tried: {}); "
      "factorisation {:.2f} s; set-up {:.2f} s",
      setup.target_vertices, setup.target_triangles, setup.markers, setup.ordering,
      setup.orderings_tried, setup.factor_seconds, setup.setup_seconds);
  if (setup.fixed_components > 0)
    spdlog::info("target: {} component(s) kept at rest ({} vertices; fixed_components)",
                 setup.fixed_components, setup.fixed_vertices);
  if (job.options.constraints == retarget::PositionConstraints::kMarkers) {
    spdlog::info(
        "constraints: {} vertices attached to their markers, weight {:.3g} ({} x the "
        "Laplacian's mean diagonal)",
        setup.attached_vertices, setup.constraint_weight, job.options.constraint_weight);
  } else {
    spdlog::info("constraints: none (the paper's method)");
  }
  if (!setup.frame_strategy.empty())
    spdlog::info("per frame: {} ({})", setup.frame_strategy, setup.frame_strategy_reason);
  spdlog::info("{} frames, {} method: median {:.2f} ms, p95 {:.2f} ms per frame; {:.1f} s in all",
               result.frames,
               job.options.method == retarget::RetargetMethod::kFast ? "fast" : "direct",
               result.median_frame_ms, result.p95_frame_ms, result.total_seconds);
  if (o.profile) {
    const auto& t = result.median_phase_timings;
    spdlog::info(
        "profile (medians): rotations {:.2f} ms, harmonic {:.2f} ms, differentials {:.2f} ms, "
        "Poisson {:.2f} ms ({} solves), output {:.2f} ms",
        t.rotations_ms, t.harmonic_ms, t.assembly_ms, t.poisson_ms, t.poisson_solves, t.output_ms);
  }
  spdlog::info("wrote {} files to {}", result.outputs.size(), job.output_folder.string());
  return kExitOk;
}

}  // namespace scanimate::app
