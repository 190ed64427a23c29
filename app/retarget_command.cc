// scanimate retarget: transfer a template motion onto a scan, offline (its
// options: retarget_options.cc).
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

}  // namespace

int RunRetarget(const RetargetCommandOptions& o) {
  retarget::OfflineRetargetJob job = o.job;
  std::string why;
  if (!job.options.IsValid(&why)) throw InputError("retarget options: " + why);
  CheckOutputLocation(job.output_folder, "--out");
  job.show_progress = !o.quiet;

  struct sigaction action {};
  action.sa_handler = RequestRetargetStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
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
