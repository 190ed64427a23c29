#pragma once
// `scanimate status` (docs/status.md): asks every daemon of the studio for
// its status on its control socket (a REQ to each ROUTER, all at once, each
// answer awaited at most a bounded time) and shows them on one screen or as
// one JSON document. Library `studio_status` (core, net): it reads only the
// `control` and `security` keys of the daemons' configs, so it needs none of
// the daemons' libraries.
//
//   std::vector<StatusTarget> targets = TargetsFromConfigFolder("/etc/scanimate");
//   zmq::context_t context;
//   std::vector<DaemonAnswer> answers = QueryDaemons(context, targets, 500ms);
//   std::cout << RenderStudioStatus(answers);
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "scanimate/net/secure_socket.h"

namespace scanimate::net {

enum class DaemonKind { kAcquire, kTracker, kRetarget };
std::string_view ToString(DaemonKind kind);  // "acquire", "tracker", "retarget"

// One daemon's control socket, as a client reaches it.
struct StatusTarget {
  DaemonKind kind = DaemonKind::kAcquire;
  std::string label;     // what the screen calls it (its config file or endpoint)
  std::string endpoint;  // connectable: a bound wildcard (* or 0.0.0.0) becomes loopback
  // CURVE, where the endpoint resolves to it: this client's key pair
  // (secret_key_file) and the daemon's public key (server_public_key_file).
  SecurityOptions security;
};

// The control endpoint a client connects to for a daemon that binds
// `bound`: tcp://*:P and tcp://0.0.0.0:P become tcp://127.0.0.1:P,
// tcp://[::]:P becomes tcp://[::1]:P; anything else is returned unchanged.
std::string ConnectableEndpoint(const std::string& bound);

// The target of a daemon's config (acquire.yaml, track.yaml,
// retarget.yaml): its `control` endpoint (the daemon's default when the
// key is absent) and, when that resolves to CURVE, the daemon's public key
// from its security.secret_key (a .key_secret holds both halves) with
// `client_secret_key` as ours. Reads only those keys (the rest of the file
// is the daemon's to check). Throws InputError naming the file and key.
StatusTarget TargetFromConfig(DaemonKind kind, const std::filesystem::path& config,
                              const std::filesystem::path& client_secret_key = {});

// The targets of the configs in `folder` that exist: acquire.yaml (and
// acquire-*.yaml, one per acquire daemon of the host), track.yaml,
// retarget.yaml, in that order.
std::vector<StatusTarget> TargetsFromConfigFolder(
    const std::filesystem::path& folder, const std::filesystem::path& client_secret_key = {});

struct DaemonAnswer {
  StatusTarget target;
  bool reachable = false;
  std::string reply;  // the status JSON as the daemon sent it (reachable)
  std::string error;  // why not reachable: "no answer within 500 ms", a CURVE key problem, ...
  double round_trip_ms = 0;
};

// Sends `status` to every target at once and waits for the answers until
// `timeout` has passed since the sending: never longer, whatever the
// daemons do. A reply that is not a JSON object counts as unreachable
// (error says so).
std::vector<DaemonAnswer> QueryDaemons(zmq::context_t& context,
                                       const std::vector<StatusTarget>& targets,
                                       std::chrono::milliseconds timeout);

// One JSON document: {"daemons": [{"kind", "label", "endpoint", "reachable",
// "error", "round_trip_ms", "status": {the daemon's answer} | null}, ...],
// "summary": {...}} (docs/status.md gives the summary's fields).
std::string StudioStatusJson(const std::vector<DaemonAnswer>& answers);

// The screen: one block per daemon with its state, per-camera fps and
// drops (acquire), IoU, lost frames and last error (tracker), the stage
// latencies (each daemon's, and the retarget daemon's end to end), an
// unreachable daemon as such. Plain text, lines of at most 100 columns.
std::string RenderStudioStatus(const std::vector<DaemonAnswer>& answers);

}  // namespace scanimate::net
