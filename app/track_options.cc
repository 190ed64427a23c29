// The options of `scanimate track` (command_line.h); running it:
// track_command.cc.
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddTrackOptions(CLI::App& app, TrackCommandOptions* o) {
  tracking::TrackSessionJob& job = o->job;
  CLI::App* sub = app.add_subcommand(
      "track", "Track the template in a session's silhouettes, or run the tracker daemon");
  sub->add_option("session", job.session, "A recorded or simulated session (docs/sessions.md)");
  sub->add_option("--out", job.output_folder,
                  "Output folder: poses.csv, joints.csv, template_reference.obj, "
                  "template_poses.pc2, tracked.bvh, report.csv, shape.json");
  sub->add_option("--shape", job.shape_file, "shape.json of an earlier run: reuse that shape");
  sub->add_option("--cameras", job.cameras,
                  "Track from these cameras only (names, comma-separated)")
      ->delimiter(',');
  sub->add_option("--config", o->config, "Run the tracker daemon: track.yaml (docs/track.md)");
  AddChoice(sub, "--rest-pose", o->rest_pose,
            {{"a", RestPoseChoice::kA}, {"t", RestPoseChoice::kT}},
            "Pose of template_reference.obj: a (A-pose, the scans' default) or t; default a");
  sub->add_option("--frames", job.max_frames, "Track only the first N frames; 0 = all")
      ->check(BoundedCount(0, 100000000))
      ->capture_default_str();
  sub->add_option("--shape-frames", job.shape_frames,
                  "Frames the shape is fitted on (without --shape)")
      ->check(BoundedCount(1, 100000))
      ->capture_default_str();
  sub->add_option("--max-iterations", job.tracker.max_iterations, "Solver iterations per frame")
      ->check(BoundedCount(1, 10000))
      ->capture_default_str();
  sub->add_option("--threads", job.tracker.threads, "Solver threads")
      ->check(BoundedCount(1, kMaxThreads))
      ->capture_default_str();
  sub->add_flag("--overwrite", job.overwrite, "Replace earlier output in the folder");
  sub->add_flag("--quiet", o->quiet, "No progress output");
}

}  // namespace scanimate::app
