// scanimate record: the cameras of an acquire.yaml into a recorded session
// (docs/sessions.md). SIGTERM/SIGINT stop it cleanly; a SIGKILL leaves every
// completed frame readable.
#include <signal.h>

#include <atomic>
#include <memory>

#include <spdlog/spdlog.h>

#include "cli_checks.h"
#include "commands.h"
#include "scanimate/acquisition/recorder.h"
#include "scanimate/core/output_location.h"

namespace scanimate::app {
namespace {

std::atomic<bool> record_stop{false};

void RequestRecordStop(int) { record_stop.store(true); }

struct RecordCommandOptions {
  std::filesystem::path config;
  acquisition::RecordOptions record;
};

int RunRecord(const RecordCommandOptions& o) {
  // Validate first, create last: the output location before any camera opens.
  CheckOutputLocation(o.record.output_folder, "--out");
  const acquisition::AcquireConfig config = acquisition::ReadAcquireConfig(o.config);
  struct sigaction action {};
  action.sa_handler = RequestRecordStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  spdlog::info("record: {} camera(s) into {}", config.cameras.size(),
               o.record.output_folder.string());
  const acquisition::RecordSummary summary = acquisition::Record(config, o.record, record_stop);
  if (o.record.check_disk) {
    spdlog::info("record: disk {:.0f} MB/s measured, the rig needs about {:.1f} MB/s",
                 summary.disk.measured_mb_s, summary.disk.required_mb_s);
  }
  spdlog::info("record: {} frames, {:.1f} MB in {:.1f} s ({:.1f} MB/s written); session in {}",
               summary.frames, summary.bytes / 1e6, summary.seconds, summary.mb_per_s(),
               o.record.output_folder.string());
  for (const std::string& error : summary.camera_errors) spdlog::warn("record: {}", error);
  return kExitOk;
}

}  // namespace

CommandRunner AddRecordCommand(CLI::App& app) {
  auto o = std::make_shared<RecordCommandOptions>();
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
  return [o]() { return RunRecord(*o); };
}

}  // namespace scanimate::app
