// scanimate live: a recorded session played live through the real daemons,
// each its own process (live/live.h, docs/live.md); SIGINT/SIGTERM end the
// run early, with the outputs of what came. Its options: live_options.cc.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <nlohmann/json.hpp>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"

namespace scanimate::app {
namespace {

std::atomic<bool> live_stop{false};
void RequestLiveStop(int) { live_stop.store(true); }

live::CrashTest ParseCrash(const std::string& text) {
  live::CrashTest crash;
  if (text.empty()) return crash;
  const std::size_t at = text.find('@');
  if (at == std::string::npos) throw InputError("live: --crash " + text + ": expected DAEMON@S");
  crash.daemon = text.substr(0, at);
  const std::string seconds = text.substr(at + 1);
  char* end = nullptr;
  crash.at_s = std::strtod(seconds.c_str(), &end);
  if (seconds.empty() || *end != '\0')
    throw InputError("live: --crash " + text + ": '" + seconds + "' is not a number of seconds");
  return crash;
}

}  // namespace

int RunLive(const LiveCommandOptions& o) {
  live::LiveOptions run = o.run;
  run.crash = ParseCrash(o.crash);
  run.program = std::filesystem::read_symlink("/proc/self/exe");
  if (run.correspondences.empty())
    run.correspondences = run.scan.parent_path() / "correspondences.json";
  struct sigaction action {};
  action.sa_handler = RequestLiveStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);

  const live::LiveReport r = live::RunLive(run, &live_stop);
  std::printf(
      "\nlive: %lld of %lld frame sets came out as scan frames (%lld dropped%s), %.1f fps%s\n",
      static_cast<long long>(r.scans), static_cast<long long>(r.frames),
      static_cast<long long>(r.dropped), r.in_order ? "" : ", some out of order", r.fps,
      r.lossless ? " (--lossless: every set tracked in order)" : "");
  std::printf(
      "live: end-to-end latency (capture stamp -> scan frame): median %.0f ms, p95 %.0f ms, "
      "max %.0f ms\n",
      r.latency_median_ms, r.latency_p95_ms, r.latency_max_ms);
  if (r.has_ground_truth)
    std::printf(
        "live: tracking error against the ground truth: %.1f mm mean (worst frame %.1f mm) "
        "over %lld tracked frames\n",
        r.mpjpe_mm, r.worst_frame_mm, static_cast<long long>(r.tracked_frames));
  std::printf("live: scan %d vertices, %d triangles; retarget daemon start-up %.1f s\n",
              r.scan_vertices, r.scan_triangles, r.retarget_startup_s);
  if (r.restarts > 0) {
    std::printf("live: %d daemon restart(s) (crash test)", r.restarts);
    if (r.resume_s >= 0)
      std::printf(", publishing again %.2f s after the kill\n", r.resume_s);
    else
      std::printf(", the restarted daemon published nothing before the end\n");
  }
  if (!r.preview_note.empty()) std::printf("live: no preview: %s\n", r.preview_note.c_str());
  std::printf("live: outputs in %s (report.json, scan/, tracked.bvh%s)\n", run.out.c_str(),
              r.preview_codec.empty() ? "" : ", preview.mp4, contact_sheet.png");
  if (o.json) {
    const nlohmann::json full = nlohmann::json::parse(r.ToJson());
    nlohmann::json line;
    for (const char* key : {"frames", "fps", "latency_median_ms", "latency_p95_ms", "dropped",
                            "mpjpe_mm", "scan_triangles"})
      line[key] = full[key];
    std::printf("%s\n", line.dump().c_str());
  }
  return live_stop.load() ? kExitFailure : kExitOk;
}

}  // namespace scanimate::app
