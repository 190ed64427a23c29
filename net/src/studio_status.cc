#include "scanimate/net/studio_status.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "scanimate/net/daemon_sockets.h"

namespace scanimate::net {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// The daemons' default control endpoints (docs/acquire.md, track.md,
// retargetd.md).
std::string DefaultControl(DaemonKind kind) {
  switch (kind) {
    case DaemonKind::kAcquire:
      return "tcp://127.0.0.1:5551";
    case DaemonKind::kTracker:
      return "tcp://127.0.0.1:5561";
    case DaemonKind::kRetarget:
      return "tcp://127.0.0.1:5571";
  }
  return "";
}

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

double Number(const json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : 0.0;
}

long long Count(const json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<long long>() : 0;
}

std::string Text(const json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_string() ? it->get<std::string>() : std::string();
}

std::string Clip(std::string text, std::size_t width) {
  if (text.size() > width) text = text.substr(0, width - 3) + "...";
  return text;
}

// The acquire daemon reports no state of its own: its cameras' states.
std::string AcquireState(const json& status) {
  const auto cameras = status.find("cameras");
  if (cameras == status.end() || !cameras->is_array() || cameras->empty()) return "no cameras";
  int streaming = 0;
  for (const json& camera : *cameras) streaming += Text(camera, "state") == "streaming";
  return streaming == static_cast<int>(cameras->size())
             ? "streaming"
             : std::to_string(streaming) + "/" + std::to_string(cameras->size()) + " streaming";
}

std::string State(const DaemonAnswer& answer, const json& status) {
  if (!answer.reachable) return "unreachable";
  return answer.target.kind == DaemonKind::kAcquire ? AcquireState(status) : Text(status, "state");
}

// A daemon's own stage latency, ms (the acquire daemon: its cameras' worst).
double StageLatency(const DaemonAnswer& answer, const json& status) {
  if (answer.target.kind != DaemonKind::kAcquire) return Number(status, "latency_ms");
  double worst = 0;
  if (const auto cameras = status.find("cameras"); cameras != status.end() && cameras->is_array())
    for (const json& camera : *cameras) worst = std::max(worst, Number(camera, "latency_ms"));
  return worst;
}

}  // namespace

std::string_view ToString(DaemonKind kind) {
  switch (kind) {
    case DaemonKind::kAcquire:
      return "acquire";
    case DaemonKind::kTracker:
      return "tracker";
    case DaemonKind::kRetarget:
      return "retarget";
  }
  return "unknown";
}

std::string ConnectableEndpoint(const std::string& bound) {
  static const std::array<std::pair<std::string_view, std::string_view>, 3> kWildcards = {{
      {"tcp://*:", "tcp://127.0.0.1:"},
      {"tcp://0.0.0.0:", "tcp://127.0.0.1:"},
      {"tcp://[::]:", "tcp://[::1]:"},
  }};
  for (const auto& [wildcard, loopback] : kWildcards) {
    if (bound.starts_with(wildcard)) return std::string(loopback) + bound.substr(wildcard.size());
  }
  return bound;
}

StatusTarget TargetFromConfig(DaemonKind kind, const fs::path& config,
                              const fs::path& client_secret_key) {
  const ConfigNode root = LoadConfig(config);
  if (!root.IsMap()) root.Fail("expected a map of keys (the daemon's config)");
  StatusTarget target;
  target.kind = kind;
  target.label = config.filename().string();
  target.endpoint = ConnectableEndpoint(root.String("control", DefaultControl(kind)));
  std::string why;
  if (!IsValidEndpoint(target.endpoint, false, &why)) root["control"].Fail(why);
  SecurityMode mode = SecurityMode::kAuto;
  fs::path daemon_secret_key;
  if (const ConfigNode security = root["security"]; security.defined()) {
    if (security.Has("mode")) {
      mode = ParseChoice<SecurityMode>(security["mode"], {{"auto", SecurityMode::kAuto},
                                                          {"none", SecurityMode::kNone},
                                                          {"curve", SecurityMode::kCurve}});
    }
    daemon_secret_key = security.Path("secret_key");
  }
  target.security.mode = mode;
  if (Resolve(target.endpoint, mode) == SecurityMode::kCurve) {
    // Checked when queried, so one daemon's missing key shows as that
    // daemon's error, not the whole screen's.
    target.security.server_public_key_file = daemon_secret_key;
    target.security.secret_key_file = client_secret_key;
  }
  return target;
}

std::vector<StatusTarget> TargetsFromConfigFolder(const fs::path& folder,
                                                  const fs::path& client_secret_key) {
  std::vector<StatusTarget> targets;
  std::vector<fs::path> acquire;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (name == "acquire.yaml" || (name.starts_with("acquire-") && name.ends_with(".yaml")))
      acquire.push_back(entry.path());
  }
  std::sort(acquire.begin(), acquire.end());
  targets.reserve(acquire.size() + 2);
  for (const fs::path& file : acquire)
    targets.push_back(TargetFromConfig(DaemonKind::kAcquire, file, client_secret_key));
  for (const auto& [name, kind] : {std::pair{"track.yaml", DaemonKind::kTracker},
                                   std::pair{"retarget.yaml", DaemonKind::kRetarget}}) {
    if (fs::exists(folder / name))
      targets.push_back(TargetFromConfig(kind, folder / name, client_secret_key));
  }
  return targets;
}

std::vector<DaemonAnswer> QueryDaemons(zmq::context_t& context,
                                       const std::vector<StatusTarget>& targets,
                                       std::chrono::milliseconds timeout) {
  std::vector<DaemonAnswer> answers(targets.size());
  std::vector<std::unique_ptr<zmq::socket_t>> sockets(targets.size());
  std::vector<Clock::time_point> sent(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i) {
    answers[i].target = targets[i];
    try {
      auto socket = std::make_unique<zmq::socket_t>(context, zmq::socket_type::req);
      socket->set(zmq::sockopt::linger, 0);
      if (targets[i].endpoint.find("://[") != std::string::npos) socket->set(zmq::sockopt::ipv6, 1);
      if (Resolve(targets[i].endpoint, targets[i].security.mode) == SecurityMode::kCurve) {
        if (targets[i].security.server_public_key_file.empty())
          throw InputError("CURVE: the daemon's config names no security.secret_key");
        if (targets[i].security.secret_key_file.empty())
          throw InputError("CURVE: give --client-key (a key pair the daemon authorises)");
      }
      ApplySecurity(*socket, SocketRole::kClient, targets[i].endpoint, targets[i].security);
      socket->connect(targets[i].endpoint);
      // A REQ queues the request until connected: never blocks here.
      socket->send(zmq::str_buffer("status"), zmq::send_flags::dontwait);
      sent[i] = Clock::now();
      sockets[i] = std::move(socket);
    } catch (const std::exception& e) {
      answers[i].error = e.what();
    }
  }
  const Clock::time_point deadline = Clock::now() + timeout;
  for (;;) {
    std::vector<zmq::pollitem_t> items;
    std::vector<std::size_t> waiting;
    for (std::size_t i = 0; i < sockets.size(); ++i) {
      if (!sockets[i]) continue;
      items.push_back({sockets[i]->handle(), 0, ZMQ_POLLIN, 0});
      waiting.push_back(i);
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (items.empty() || left.count() <= 0) break;
    try {
      zmq::poll(items, left);
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      break;  // a signal: report what came
    }
    for (std::size_t k = 0; k < items.size(); ++k) {
      if (!(items[k].revents & ZMQ_POLLIN)) continue;
      const std::size_t i = waiting[k];
      zmq::message_t reply;
      if (sockets[i]->recv(reply, zmq::recv_flags::dontwait)) {
        DaemonAnswer& answer = answers[i];
        answer.round_trip_ms =
            std::chrono::duration<double, std::milli>(Clock::now() - sent[i]).count();
        answer.reply = reply.to_string();
        const json parsed = json::parse(answer.reply, nullptr, false);
        answer.reachable = parsed.is_object() && !parsed.contains("error");
        if (!answer.reachable)
          answer.error = "answered, but not with a status: " + Clip(answer.reply, 80);
      }
      sockets[i].reset();
    }
  }
  for (std::size_t i = 0; i < sockets.size(); ++i) {
    if (sockets[i]) {
      answers[i].error = "no answer within " + std::to_string(timeout.count()) + " ms";
    }
  }
  return answers;
}

std::string StudioStatusJson(const std::vector<DaemonAnswer>& answers) {
  json daemons = json::array();
  int reachable = 0, cameras = 0, streaming = 0;
  long long camera_drops = 0;
  json latency = json::object();
  for (const DaemonAnswer& answer : answers) {
    json status = answer.reachable ? json::parse(answer.reply, nullptr, false) : json();
    if (status.is_discarded()) status = json();
    daemons.push_back({{"kind", std::string(ToString(answer.target.kind))},
                       {"label", answer.target.label},
                       {"endpoint", answer.target.endpoint},
                       {"reachable", answer.reachable},
                       {"state", State(answer, status)},
                       {"error", answer.error},
                       {"round_trip_ms", answer.round_trip_ms},
                       {"status", status}});
    if (!answer.reachable) continue;
    ++reachable;
    if (answer.target.kind == DaemonKind::kAcquire) {
      if (const auto c = status.find("cameras"); c != status.end() && c->is_array()) {
        for (const json& camera : *c) {
          ++cameras;
          streaming += Text(camera, "state") == "streaming";
          camera_drops += Count(camera, "drops");
        }
      }
    }
    const std::string stage(ToString(answer.target.kind));
    latency[stage] = std::max(latency.value(stage, 0.0), StageLatency(answer, status));
    if (answer.target.kind == DaemonKind::kRetarget) {
      latency["end_to_end"] = Number(status, "capture_latency_ms");
      latency["end_to_end_p95"] = Number(status, "capture_latency_p95_ms");
    }
  }
  const json summary = {{"daemons", answers.size()},    {"reachable", reachable},
                        {"cameras", cameras},           {"cameras_streaming", streaming},
                        {"camera_drops", camera_drops}, {"latency_ms", latency}};
  return json{{"daemons", daemons}, {"summary", summary}}.dump();
}

std::string RenderStudioStatus(const std::vector<DaemonAnswer>& answers) {
  std::string out;
  auto line = [&out](const std::string& text) { out += Clip(text, 100) + "\n"; };
  char row[256];
  std::snprintf(row, sizeof(row), "%-9s %-24s %-14s %7s %10s  %s", "DAEMON", "ENDPOINT", "STATE",
                "FPS", "LATENCY ms", "DETAILS");
  line(row);
  for (const DaemonAnswer& answer : answers) {
    const json status = answer.reachable ? json::parse(answer.reply, nullptr, false) : json();
    const std::string kind(ToString(answer.target.kind));
    const std::string state = State(answer, status);
    if (!answer.reachable) {
      std::snprintf(row, sizeof(row), "%-9s %-24s %-14s %7s %10s  %s", kind.c_str(),
                    Clip(answer.target.endpoint, 24).c_str(), state.c_str(), "-", "-",
                    answer.error.c_str());
      line(row);
      continue;
    }
    std::string details;
    double fps = Number(status, "fps");
    switch (answer.target.kind) {
      case DaemonKind::kAcquire: {
        details = "host " + Text(status, "host");
        fps = 0;
        if (const auto c = status.find("cameras"); c != status.end() && c->is_array())
          for (const json& camera : *c) fps = std::max(fps, Number(camera, "fps"));
        break;
      }
      case DaemonKind::kTracker:
        details = "IoU " + Format("%.3f", Number(status, "iou")) + " (min " +
                  Format("%.3f", Number(status, "min_iou")) + "), lost " +
                  std::to_string(Count(status, "lost_frames")) + ", skipped " +
                  std::to_string(Count(status, "skipped_sets")) + ", dropped " +
                  std::to_string(Count(status, "dropped_messages")) + ", late " +
                  std::to_string(Count(status, "late_frames"));
        break;
      case DaemonKind::kRetarget:
        details = "end to end " + Format("%.1f", Number(status, "capture_latency_ms")) +
                  " ms (p95 " + Format("%.1f", Number(status, "capture_latency_p95_ms")) +
                  "), p95 " + Format("%.1f", Number(status, "latency_p95_ms")) + ", out " +
                  std::to_string(Count(status, "frames_out")) + ", skipped " +
                  std::to_string(Count(status, "skipped")) + ", dropped " +
                  std::to_string(Count(status, "dropped"));
        break;
    }
    std::snprintf(row, sizeof(row), "%-9s %-24s %-14s %7.1f %10.1f", kind.c_str(),
                  Clip(answer.target.endpoint, 24).c_str(), Clip(state, 14).c_str(), fps,
                  StageLatency(answer, status));
    // The details beside the figures when they fit, else on a line of their own.
    if (std::string(row).size() + 2 + details.size() <= 100) {
      line(std::string(row) + "  " + details);
    } else {
      line(row);
      line("    " + details);
    }
    if (answer.target.kind == DaemonKind::kAcquire) {
      if (const auto c = status.find("cameras"); c != status.end() && c->is_array()) {
        for (const json& camera : *c) {
          const std::string error = Text(camera, "last_error");
          std::snprintf(row, sizeof(row), "  %-32s %-14s %7.1f %10.1f  drops %lld, published %lld",
                        Clip(Text(camera, "name"), 32).c_str(),
                        Clip(Text(camera, "state"), 14).c_str(), Number(camera, "fps"),
                        Number(camera, "latency_ms"), Count(camera, "drops"),
                        Count(camera, "published"));
          line(std::string(row) + (error.empty() ? "" : ", " + error));
        }
      }
    }
    if (const std::string error = Text(status, "last_error"); !error.empty())
      line("  last error: " + error);
  }
  return out;
}

}  // namespace scanimate::net
