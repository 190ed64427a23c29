// scanimate record: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddRecordOptions(CLI::App& app, RecordCommandOptions* o) {
  CLI::App* sub =
      app.add_subcommand("record", "Record the cameras of an acquire.yaml into a session");
  sub->add_option("--config", o->config, "acquire.yaml (the cameras and their plates)")->required();
  sub->add_option("--out", o->record.output_folder, "Session folder to create")->required();
  sub->add_option("--frames", o->record.frames, "Frames per camera (0: until stopped)")
      ->capture_default_str()
      ->check(BoundedCount(0, 100'000'000));
  sub->add_option("--duration", o->record.duration_s, "Seconds (0: until stopped)")
      ->capture_default_str()
      ->check(FiniteNumber(0, 366.0 * 24 * 3600));
  sub->add_option("--calibration", o->record.calibration,
                  "calibration.yaml to store with the session");
  sub->add_flag("!--no-masks", o->record.write_masks, "Do not extract and store silhouettes");
  sub->add_flag("!--no-disk-check", o->record.check_disk, "Skip the disk speed check");
}

}  // namespace scanimate::app
