// scanimate status: its options (command_line.h); running it: status_command.cc.
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddStatusOptions(CLI::App& app, StatusCommandOptions* o) {
  CLI::App* sub = app.add_subcommand(
      "status", "Show every daemon's state, fps, drops and latency (their control sockets)");
  sub->add_option("--config-dir", o->config_folder,
                  "Folder of the daemons' configs (acquire.yaml, acquire-*.yaml, track.yaml, "
                  "retarget.yaml); default /etc/scanimate, not read when endpoints are given")
      ->each([o](const std::string&) { o->config_folder_given = true; });
  sub->add_option("--acquire", o->acquire, "An acquire daemon's control endpoint (repeatable)");
  sub->add_option("--tracker", o->tracker, "The tracker daemon's control endpoint");
  sub->add_option("--retarget", o->retarget, "The retarget daemon's control endpoint");
  sub->add_option("--client-key", o->client_key,
                  "CURVE: this client's .key_secret, authorised by the daemons");
  sub->add_flag("--json", o->json, "Print the status once as JSON (docs/status.md)");
  sub->add_option("--interval", o->interval_s, "Seconds between refreshes")
      ->check(FiniteNumber(0.05, 3600))
      ->capture_default_str();
  sub->add_option("--count", o->count, "Refresh N times, then exit; 0: until interrupted")
      ->check(BoundedCount(0, 100000000))
      ->capture_default_str();
  sub->add_option("--timeout-ms", o->timeout_ms,
                  "The most each refresh waits for the daemons' answers")
      ->check(BoundedCount(1, 60000))
      ->capture_default_str();
}

}  // namespace scanimate::app
