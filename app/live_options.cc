// scanimate live: its options (command_line.h); running it: live_command.cc.
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddLiveOptions(CLI::App& app, LiveCommandOptions* o) {
  live::LiveOptions& run = o->run;
  CLI::App* sub = app.add_subcommand(
      "live",
      "Play a session live through the real daemons (acquire, track, retarget) and "
      "record the deformed scan stream");
  sub->add_option("session", run.session, "The session replayed as the cameras")->required();
  sub->add_option("--tracked", run.tracked,
                  "A `scanimate track` output of this performer (shape.json, "
                  "template_reference.obj)")
      ->required();
  sub->add_option("--scan", run.scan, "The scan to deform (OBJ/PLY)")->required();
  sub->add_option("--correspondences", run.correspondences,
                  "Its markers; default: correspondences.json beside the scan");
  sub->add_option("--out", run.out,
                  "Output folder (new or empty): scan/ (PLY per frame, animation.pc2), "
                  "tracked.bvh, preview.mp4, contact_sheet.png, report.json, config/, logs/")
      ->required();
  sub->add_option("--hosts", run.hosts, "Acquire daemons; the cameras are split between them")
      ->check(BoundedCount(1, 5))
      ->capture_default_str();
  sub->add_option("--port-base", run.port_base,
                  "First port: acquire k on +2k/+2k+1, the tracker +10/+11, retarget +20/+21")
      ->check(BoundedCount(1024, 65514))
      ->capture_default_str();
  sub->add_option("--tracker-threads", run.tracker_threads, "The tracker daemon's threads")
      ->check(BoundedCount(1, 256))
      ->capture_default_str();
  sub->add_option("--tracker-budget-ms", run.tracker_budget_ms,
                  "The tracker's time per frame; 0: none (every frame solved fully, the sets "
                  "that came meanwhile skipped)")
      ->check(FiniteNumber(0, 60000))
      ->capture_default_str();
  sub->add_option("--retarget-threads", run.retarget_threads,
                  "The retarget daemon's threads; 0: chosen by timing")
      ->check(BoundedCount(0, 256))
      ->capture_default_str();
  sub->add_option("--preview-camera", run.preview_camera, "The camera the preview is seen from")
      ->check(BoundedCount(0, 1000))
      ->capture_default_str();
  sub->add_flag("--lossless", run.lossless,
                "Track and deform every frame set, in order: nothing skipped, the latency "
                "grows while the chain is slower than the rig (default: the newest is taken)");
  sub->add_flag("!--no-ply", run.record_ply, "Record only the PC2, no PLY per frame (no preview)");
  sub->add_flag("!--no-preview", run.preview, "No preview video or contact sheet");
  sub->add_option("--crash", o->crash,
                  "Crash test: SIGKILL a daemon (acquire: the first host's, tracker or retarget) S "
                  "seconds into the replay, then start it again, as systemd would: DAEMON@S");
  sub->add_flag("--json", o->json, "Print the report (report.json) as one line last");
  sub->add_flag("--quiet", run.quiet, "No progress lines");
}

}  // namespace scanimate::app
