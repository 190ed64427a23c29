// scanimate record: the cameras of an acquire.yaml into a recorded session
// (docs/sessions.md). SIGTERM/SIGINT stop it cleanly; a SIGKILL leaves every
// completed frame readable. Its options: record_options.cc.
#include <signal.h>

#include <atomic>
#include <string>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/acquisition/recorder.h"
#include "scanimate/core/output_location.h"

namespace scanimate::app {
namespace {

std::atomic<bool> record_stop{false};

void RequestRecordStop(int) { record_stop.store(true); }

}  // namespace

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
  if (summary.camera_errors.empty()) return kExitOk;
  // A camera that failed lost frames: the session keeps every good frame
  // (the others' and the failed camera's before its fault), but lacks these,
  // so the run is not a success (docs/acquire.md).
  std::string errors;
  for (const std::string& error : summary.camera_errors) errors += "; " + error;
  spdlog::error("record: the session in {} is incomplete, {} camera(s) lost frames{}",
                o.record.output_folder.string(), summary.camera_errors.size(), errors);
  return kExitBadInput;
}

}  // namespace scanimate::app
