// scanimate acquire: the acquire daemon of one capture host (a thin main
// around acquisition's AcquireDaemon): cameras -> silhouettes -> `sil`
// messages, status on the control socket, SIGTERM stops cleanly, systemd's
// READY and WATCHDOG notifications.
#include <signal.h>
#include <systemd/sd-daemon.h>

#include <atomic>
#include <memory>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "scanimate/acquisition/acquire.h"

namespace scanimate::app {
namespace {

std::atomic<bool> stop_requested{false};

void RequestStop(int) { stop_requested.store(true); }

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = RequestStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

int RunAcquire(const std::filesystem::path& config_file) {
  const acquisition::AcquireConfig config = acquisition::ReadAcquireConfig(config_file);
  acquisition::AcquireDaemon daemon(config);
  InstallStopHandlers();
  spdlog::info("acquire: {} camera(s) of host '{}'; publishing on {}, control on {}",
               config.cameras.size(), config.host, daemon.publish_endpoint(),
               daemon.control_endpoint());
  daemon.Run(
      stop_requested,
      [] {
        sd_notify(0, "READY=1\nSTATUS=streaming");
        spdlog::info("acquire: streaming");
      },
      [&daemon] {
        sd_notify(0, "WATCHDOG=1");
        for (const acquisition::CameraStatus& s : daemon.Status()) {
          spdlog::debug("acquire: {} {} {:.1f} fps, {} published, {} drops, latency {:.1f} ms",
                        s.name, acquisition::CameraStateName(s.state), s.fps, s.published,
                        s.camera.dropped, s.latency_ms);
        }
      });
  sd_notify(0, "STOPPING=1");
  for (const acquisition::CameraStatus& s : daemon.Status()) {
    spdlog::info("acquire: {}: {} silhouettes published, {} frames, {} drops, {} reconnects",
                 s.name, s.published, s.camera.frames, s.camera.dropped, s.camera.reconnects);
  }
  spdlog::info("acquire: stopped");
  return kExitOk;
}

}  // namespace

CommandRunner AddAcquireCommand(CLI::App& app) {
  auto config = std::make_shared<std::filesystem::path>();
  CLI::App* sub = app.add_subcommand("acquire", "Run the acquire daemon of this capture host");
  sub->add_option("--config", *config, "acquire.yaml (docs/acquire.md)")->required();
  return [config]() { return RunAcquire(*config); };
}

}  // namespace scanimate::app
