// scanimate status: asks every daemon's control socket for its status
// (net/studio_status.h) and redraws one screen every --interval seconds
// (plain ANSI: home, clear), or prints one JSON document with --json. An
// unreachable daemon is shown as such after --timeout-ms: it never hangs.
// Its options: status_options.cc.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <thread>
#include <tuple>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/net/daemon_sockets.h"
#include "scanimate/net/studio_status.h"

namespace scanimate::app {
namespace {

std::atomic<bool> status_stop{false};

void RequestStatusStop(int) { status_stop.store(true); }

std::vector<net::StatusTarget> Targets(const StatusCommandOptions& o) {
  std::vector<net::StatusTarget> targets;
  const bool endpoints_given = !o.acquire.empty() || !o.tracker.empty() || !o.retarget.empty();
  if (!endpoints_given || o.config_folder_given) {
    targets = net::TargetsFromConfigFolder(o.config_folder, o.client_key);
    if (targets.empty() && !endpoints_given) {
      throw InputError("status: " + o.config_folder.string() +
                       " has no acquire.yaml, acquire-*.yaml, track.yaml or retarget.yaml; "
                       "give --config-dir or the endpoints (--acquire, --tracker, --retarget)");
    }
  }
  for (const auto& [endpoints, kind, option] :
       {std::tuple{&o.acquire, net::DaemonKind::kAcquire, "--acquire"},
        std::tuple{&o.tracker, net::DaemonKind::kTracker, "--tracker"},
        std::tuple{&o.retarget, net::DaemonKind::kRetarget, "--retarget"}}) {
    for (const std::string& endpoint : *endpoints) {
      std::string why;
      if (!net::IsValidEndpoint(endpoint, false, &why))
        throw InputError(std::string("status: ") + option + ": " + why);
      net::StatusTarget target;
      target.kind = kind;
      target.label = endpoint;
      target.endpoint = endpoint;
      if (!net::EndpointIsLoopback(endpoint)) {
        throw InputError(std::string("status: ") + option + " " + endpoint +
                         ": not loopback; name the daemon's config (--config-dir) so its CURVE "
                         "key is known");
      }
      targets.push_back(target);
    }
  }
  return targets;
}

}  // namespace

int RunStatus(const StatusCommandOptions& o) {
  const std::vector<net::StatusTarget> targets = Targets(o);
  const std::chrono::milliseconds timeout(o.timeout_ms);
  zmq::context_t context(1);
  if (o.json) {
    std::printf("%s\n",
                net::StudioStatusJson(net::QueryDaemons(context, targets, timeout)).c_str());
    return kExitOk;
  }
  struct sigaction action {};
  action.sa_handler = RequestStatusStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  using Clock = std::chrono::steady_clock;
  for (int round = 0; !status_stop.load() && (o.count == 0 || round < o.count); ++round) {
    const Clock::time_point start = Clock::now();
    const std::string screen =
        net::RenderStudioStatus(net::QueryDaemons(context, targets, timeout));
    const std::time_t now = std::time(nullptr);
    char clock[32];
    std::tm local{};
    localtime_r(&now, &local);
    std::strftime(clock, sizeof(clock), "%Y-%m-%d %H:%M:%S", &local);
    // Home, clear the screen, then the whole screen in one write.
    std::printf("\x1b[H\x1b[2Jscanimate status  %s  (every %.3g s; Ctrl-C quits)\n\n%s", clock,
                o.interval_s, screen.c_str());
    std::fflush(stdout);
    if (o.count != 0 && round + 1 >= o.count) break;
    const Clock::time_point next = start + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(o.interval_s));
    while (!status_stop.load() && Clock::now() < next)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return kExitOk;
}

}  // namespace scanimate::app
