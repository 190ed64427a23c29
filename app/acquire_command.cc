// scanimate acquire: the acquire daemon of one capture host (a thin main
// around acquisition's AcquireDaemon): cameras -> silhouettes -> `sil`
// messages, status on the control socket, SIGTERM stops cleanly, systemd's
// READY and WATCHDOG notifications. Its options: acquire_options.cc.
#include <signal.h>
#include <systemd/sd-daemon.h>

#include <atomic>

#include <spdlog/spdlog.h>

#include "command_line.h"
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

}  // namespace

int RunAcquire(const AcquireCommandOptions& o) {
  const acquisition::AcquireConfig config = acquisition::ReadAcquireConfig(o.config);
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

}  // namespace scanimate::app
