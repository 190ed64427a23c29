#include "scanimate/retarget/retarget_daemon.h"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <zmq.hpp>

#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/net/daemon_sockets.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/scan_recorder.h"

namespace scanimate::retarget {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// Latency samples kept for the median and p95 (10 s at 25 fps).
constexpr std::size_t kLatencySamples = 250;
// Messages read from one socket per turn of the loop (the rest next turn).
constexpr int kMaxMessagesPerTurn = 1000;
// Without skip_when_behind, the poses waiting to be deformed: 10 s at 25 fps.
constexpr std::size_t kMaxWaitingPoses = 250;

std::int64_t RealtimeNs() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000LL + now.tv_nsec;
}

std::string ReadEndpoint(const ConfigNode& node, bool bind) {
  const std::string endpoint = node.AsString();
  std::string why;
  if (!net::IsValidEndpoint(endpoint, bind, &why)) node.Fail(why);
  return endpoint;
}

std::string ReadBindEndpoint(const ConfigNode& root, const std::string& key,
                             const std::string& fallback) {
  return root.Has(key) ? ReadEndpoint(root[key], true) : fallback;
}

void ReadSecurity(const ConfigNode& root, RetargetDaemonConfig* config) {
  const ConfigNode security = root["security"];
  if (security.defined()) {
    security.CheckKeys({"mode", "secret_key", "authorised_keys", "server_key"});
    if (security.Has("mode")) {
      config->security.mode =
          ParseChoice<net::SecurityMode>(security["mode"], {{"auto", net::SecurityMode::kAuto},
                                                            {"none", net::SecurityMode::kNone},
                                                            {"curve", net::SecurityMode::kCurve}});
    }
    config->security.secret_key_file = security.Path("secret_key");
    config->security.authorised_keys_folder = security.Path("authorised_keys");
    config->security.server_public_key_file = security.Path("server_key");
  }
  auto reason = [config](const std::string& endpoint) {
    return config->security.mode == net::SecurityMode::kCurve
               ? std::string("needed for security.mode curve")
               : "needed: " + endpoint +
                     " is not loopback, so CURVE is on (set security.mode: none to opt out)";
  };
  // Our bound sockets are CURVE servers; the subscriptions CURVE clients.
  for (const std::string& endpoint : {config->publish, config->control}) {
    if (net::Resolve(endpoint, config->security.mode) != net::SecurityMode::kCurve) continue;
    if (config->security.secret_key_file.empty()) security.FailKey("secret_key", reason(endpoint));
    if (config->security.authorised_keys_folder.empty())
      security.FailKey("authorised_keys", reason(endpoint));
  }
  for (const std::string& endpoint : config->subscribe) {
    if (net::Resolve(endpoint, config->security.mode) != net::SecurityMode::kCurve) continue;
    if (config->security.secret_key_file.empty()) security.FailKey("secret_key", reason(endpoint));
    if (config->security.server_public_key_file.empty())
      security.FailKey("server_key", reason(endpoint));
  }
}

void ReadRetargetOptions(const ConfigNode& node, RetargetOptions* options) {
  node.CheckKeys({"method", "constraints", "constraint_weight", "translation", "body_scale",
                  "ordering", "threads", "setup_cache"});
  if (node.Has("method")) {
    options->method = ParseChoice<RetargetMethod>(
        node["method"], {{"fast", RetargetMethod::kFast}, {"direct", RetargetMethod::kDirect}});
  }
  if (node.Has("constraints")) {
    options->constraints = ParseChoice<PositionConstraints>(
        node["constraints"],
        {{"markers", PositionConstraints::kMarkers}, {"none", PositionConstraints::kNone}});
  }
  options->constraint_weight = node.Number("constraint_weight", options->constraint_weight, 0,
                                           RetargetOptions::kMaxConstraintWeight);
  if (node.Has("constraint_weight") && options->constraint_weight <= 0)
    node["constraint_weight"].Fail("must be positive");
  if (node.Has("translation")) {
    options->translation = ParseChoice<TranslationMode>(
        node["translation"],
        {{"markers", TranslationMode::kMarkerCentroid}, {"none", TranslationMode::kNone}});
  }
  options->body_scale =
      node.Number("body_scale", options->body_scale, 0, RetargetOptions::kMaxBodyScale);
  if (node.Has("ordering")) {
    options->ordering = ParseChoice<FillReducingOrdering>(
        node["ordering"], {{"auto", FillReducingOrdering::kAuto},
                           {"amd", FillReducingOrdering::kAmd},
                           {"metis", FillReducingOrdering::kMetis}});
  }
  options->num_threads = static_cast<int>(
      node.Integer("threads", options->num_threads, 0, RetargetOptions::kMaxThreads));
  if (node.Has("setup_cache")) {
    options->setup_cache = node.Path("setup_cache");
    if (options->method != RetargetMethod::kFast)
      node["setup_cache"].Fail("only the fast method has a set-up to cache (method: fast)");
  }
  std::string why;
  if (!options->IsValid(&why)) node.Fail(why);
}

LatencySummary Summarise(const std::deque<double>& samples) {
  LatencySummary summary;
  if (samples.empty()) return summary;
  std::vector<double> sorted(samples.begin(), samples.end());
  std::sort(sorted.begin(), sorted.end());
  summary.samples = static_cast<int>(sorted.size());
  summary.median_ms = sorted[sorted.size() / 2];
  summary.p95_ms = sorted[std::min(sorted.size() - 1, (sorted.size() * 95) / 100)];
  return summary;
}

void Keep(std::deque<double>* samples, double value) {
  samples->push_back(value);
  while (samples->size() > kLatencySamples) samples->pop_front();
}

}  // namespace

RetargetDaemonConfig ReadRetargetDaemonConfig(const fs::path& file) {
  const ConfigNode root = LoadConfig(file);
  root.CheckKeys({"name", "subscribe", "publish", "control", "security", "template_reference",
                  "target", "correspondences", "scan_id", "retarget", "record", "skip_when_behind",
                  "watchdog_interval_s"});
  RetargetDaemonConfig config;
  config.source = file;
  config.name = root.String("name", config.name);
  if (config.name.empty() || config.name.size() > net::kMaxNameBytes)
    root["name"].Fail("must be 1.." + std::to_string(net::kMaxNameBytes) + " bytes");
  if (const ConfigNode subscribe = root["subscribe"]; subscribe.defined()) {
    config.subscribe.clear();
    if (subscribe.IsSequence()) {
      if (subscribe.size() == 0) subscribe.Fail("expected a non-empty list of endpoints");
      for (std::size_t i = 0; i < subscribe.size(); ++i)
        config.subscribe.push_back(ReadEndpoint(subscribe[i], false));
    } else {
      config.subscribe.push_back(ReadEndpoint(subscribe, false));
    }
  }
  config.publish = ReadBindEndpoint(root, "publish", config.publish);
  config.control = ReadBindEndpoint(root, "control", config.control);
  if (config.publish == config.control && !config.publish.ends_with(":*"))
    root["control"].Fail("the same endpoint as publish");
  ReadSecurity(root, &config);

  for (const char* key : {"template_reference", "target", "correspondences"}) {
    if (!root.Has(key)) {
      root.FailKey(key, std::string("missing (") +
                            (std::string(key) == "template_reference"
                                 ? "the template in its rest pose, e.g. a `scanimate track` "
                                   "output's template_reference.obj"
                             : std::string(key) == "target" ? "the scan to deform, OBJ/PLY"
                                                            : "the marker pairs, JSON") +
                            ")");
    }
  }
  config.template_reference = root.Path("template_reference");
  config.target = root.Path("target");
  config.correspondences = root.Path("correspondences");
  config.scan_id = root.String("scan_id", config.target.filename().string());
  if (config.scan_id.empty() || config.scan_id.size() > net::kMaxNameBytes)
    root["scan_id"].Fail("must be 1.." + std::to_string(net::kMaxNameBytes) + " bytes");
  if (const ConfigNode retarget = root["retarget"]; retarget.defined())
    ReadRetargetOptions(retarget, &config.retarget);

  if (const ConfigNode record = root["record"]; record.defined()) {
    record.CheckKeys({"folder", "ply", "pc2"});
    if (!record.Has("folder")) record.FailKey("folder", "missing (where the frames go)");
    config.record_folder = record.Path("folder");
    config.record_ply = record.Bool("ply", true);
    config.record_pc2 = record.Bool("pc2", false);
    if (!config.record_ply && !config.record_pc2)
      record.Fail("records nothing: set ply or pc2 to true (or leave record out)");
  }
  config.skip_when_behind = root.Bool("skip_when_behind", config.skip_when_behind);
  config.watchdog_interval_s =
      root.Number("watchdog_interval_s", config.watchdog_interval_s, 0.01, 3599);
  return config;
}

// ------------------------------------------------------------ daemon ------

struct RetargetDaemon::Impl {
  RetargetDaemonConfig config;
  std::optional<Retargeter> retargeter;
  int template_vertices = 0;
  std::unique_ptr<ScanRecorder> recorder;

  zmq::context_t context{1};
  std::unique_ptr<net::CurveAuthenticator> authenticator;
  zmq::socket_t publisher{context, zmq::socket_type::pub};
  zmq::socket_t control{context, zmq::socket_type::router};
  std::vector<zmq::socket_t> subscribers;

  std::uint64_t scan_sequence = 0;
  Vertices posed;     // the pose's vertices in double
  Vertices deformed;  // the retargeter's output

  mutable std::mutex mutex;  // guards status and the samples below
  RetargetDaemonStatus status;
  std::deque<Clock::time_point> recent;   // publish times of the last 2 s
  std::deque<double> latency_ms;          // receive -> publish
  std::deque<double> capture_latency_ms;  // capture -> publish

  void Bind(zmq::socket_t& socket, const std::string& endpoint) {
    if (endpoint.find("://[") != std::string::npos) socket.set(zmq::sockopt::ipv6, 1);
    net::ApplySecurity(socket, net::SocketRole::kServer, endpoint, config.security,
                       authenticator.get());
    try {
      socket.bind(endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.source.string() + ": cannot bind " + endpoint + ": " + e.what());
    }
  }

  void Drop(const std::string& why) {
    std::lock_guard lock(mutex);
    ++status.dropped;
    status.last_error = why;
  }

  // The valid poses received and not yet deformed, oldest first.
  std::deque<net::PoseMessage> waiting;

  // Reads what is waiting on `socket` into `waiting`. With skip_when_behind
  // only the newest is kept (the older ones are skipped, counted); without,
  // all of them, up to kMaxWaitingPoses.
  void Receive(zmq::socket_t& socket) {
    for (int received = 0; received < kMaxMessagesPerTurn; ++received) {
      net::WireMessage message;
      if (!net::ReceiveMessage(socket, &message, zmq::recv_flags::dontwait)) return;
      net::DecodeError error;
      std::optional<net::PoseMessage> pose = net::DecodePose(net::View(message), &error);
      if (!pose) {
        Drop("pose message: " + error.message);
        continue;
      }
      if (pose->vertices.rows() != template_vertices) {
        Drop("pose message from " + pose->envelope.sender + " (frame " +
             std::to_string(pose->stamp.frame_index) +
             "): " + std::to_string(pose->vertices.rows()) +
             " vertices, the template reference has " + std::to_string(template_vertices) +
             (pose->vertices.rows() == 0 ? " (track.yaml send_vertices: false?)" : ""));
        continue;
      }
      waiting.push_back(std::move(*pose));
      const std::size_t keep = config.skip_when_behind ? 1 : kMaxWaitingPoses;
      std::lock_guard lock(mutex);
      ++status.frames_in;
      while (waiting.size() > keep) {
        waiting.pop_front();
        ++status.skipped;
      }
    }
  }

  void Process(const net::PoseMessage& pose, Clock::time_point received) {
    const auto start = Clock::now();
    posed = pose.vertices.cast<double>();
    try {
      retargeter->Deform(posed, &deformed);
    } catch (const std::exception& e) {
      retargeter->Reset();
      Drop("frame " + std::to_string(pose.stamp.frame_index) + ": " + e.what());
      return;
    }
    const double deform_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    net::ScanMessage scan;
    scan.envelope.sender = config.name;
    scan.envelope.sequence = scan_sequence++;
    scan.stamp = pose.stamp;
    scan.scan_id = config.scan_id;
    scan.vertices = deformed.cast<float>();
    net::SendMessage(publisher, net::EncodeScan(scan), zmq::send_flags::dontwait);
    const Clock::time_point now = Clock::now();
    const double capture_ms =
        static_cast<double>(RealtimeNs() - pose.stamp.host_timestamp_ns) * 1e-6;

    bool recorded = true;
    if (recorder) recorded = recorder->Push(pose.stamp.frame_index, deformed);
    std::lock_guard lock(mutex);
    ++status.frames_out;
    status.deform_ms = deform_ms;
    status.last_frame_index = pose.stamp.frame_index;
    Keep(&latency_ms, std::chrono::duration<double, std::milli>(now - received).count());
    if (capture_ms >= 0 && capture_ms <= 60'000) Keep(&capture_latency_ms, capture_ms);
    recent.push_back(now);
    while (!recent.empty() && now - recent.front() > std::chrono::seconds(2)) recent.pop_front();
    if (!recorded) {
      status.last_error = "recording: frame " + std::to_string(pose.stamp.frame_index) +
                          " not written (the disk is behind by " +
                          std::to_string(ScanRecorder::kQueueFrames) + " frames)";
    }
  }
};

RetargetDaemon::RetargetDaemon(const RetargetDaemonConfig& config)
    : impl_(std::make_unique<Impl>()) {
  Impl& impl = *impl_;
  impl.config = config;
  const auto start = Clock::now();
  const Mesh reference = ReadMesh(config.template_reference);
  const Mesh target = ReadMesh(config.target);
  for (const auto& [mesh, file] :
       {std::pair{&reference, &config.template_reference}, std::pair{&target, &config.target}}) {
    if (mesh->F.rows() == 0) throw InputError(file->string() + ": no triangles");
  }
  const Correspondences correspondences = ReadCorrespondences(config.correspondences);
  impl.retargeter.emplace(target, reference, correspondences, config.retarget);
  impl.template_vertices = static_cast<int>(reference.V.rows());
  impl.status.startup_s = std::chrono::duration<double>(Clock::now() - start).count();
  impl.status.scan_vertices = static_cast<int>(target.V.rows());
  impl.status.scan_triangles = static_cast<int>(target.F.rows());
  impl.status.template_vertices = impl.template_vertices;
  impl.status.state = "waiting";

  if (!config.security.authorised_keys_folder.empty()) {
    impl.authenticator = std::make_unique<net::CurveAuthenticator>(
        impl.context, net::ReadAuthorisedKeys(config.security.authorised_keys_folder));
  }
  impl.publisher.set(zmq::sockopt::sndhwm, 100);
  impl.publisher.set(zmq::sockopt::linger, 0);
  impl.control.set(zmq::sockopt::linger, 0);
  impl.control.set(zmq::sockopt::router_mandatory, 0);
  impl.Bind(impl.publisher, config.publish);
  impl.Bind(impl.control, config.control);
  for (const std::string& endpoint : config.subscribe) {
    zmq::socket_t& socket = impl.subscribers.emplace_back(impl.context, zmq::socket_type::sub);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::rcvhwm, 1000);
    if (endpoint.find("://[") != std::string::npos) socket.set(zmq::sockopt::ipv6, 1);
    net::ApplySecurity(socket, net::SocketRole::kClient, endpoint, config.security);
    socket.set(zmq::sockopt::subscribe, std::string(net::kPoseTopic));
    try {
      socket.connect(endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.source.string() + ": cannot connect " + endpoint + ": " + e.what());
    }
  }
  if (!config.record_folder.empty()) {
    try {
      impl.recorder = std::make_unique<ScanRecorder>(
          ScanRecording{config.record_folder, config.record_ply, config.record_pc2}, target);
    } catch (const fs::filesystem_error& e) {
      throw InputError(config.source.string() + ": record.folder: " + e.what());
    }
  }
}

RetargetDaemon::~RetargetDaemon() = default;

std::string RetargetDaemon::publish_endpoint() const {
  return impl_->publisher.get(zmq::sockopt::last_endpoint);
}
std::string RetargetDaemon::control_endpoint() const {
  return impl_->control.get(zmq::sockopt::last_endpoint);
}
const RetargetSetupSummary& RetargetDaemon::setup_summary() const {
  return impl_->retargeter->setup_summary();
}

void RetargetDaemon::Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready,
                         const std::function<void()>& on_alive) {
  Impl& impl = *impl_;
  {
    std::lock_guard lock(impl.mutex);
    impl.status.state = "running";
  }
  if (on_ready) on_ready();
  std::vector<zmq::pollitem_t> items;
  for (zmq::socket_t& socket : impl.subscribers)
    items.push_back({socket.handle(), 0, ZMQ_POLLIN, 0});
  items.push_back({impl.control.handle(), 0, ZMQ_POLLIN, 0});
  Clock::time_point last_alive = Clock::now();
  const auto alive_interval = std::chrono::duration<double>(impl.config.watchdog_interval_s);
  auto answer = [this](const std::string& request) {
    return request == "status" ? StatusJson() : net::UnknownRequestReply(request);
  };
  while (!stop.load()) {
    try {
      // No wait while poses are queued.
      zmq::poll(items, std::chrono::milliseconds(impl.waiting.empty() ? 5 : 0));
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      continue;  // a signal (SIGTERM sets `stop`)
    }
    for (zmq::socket_t& socket : impl.subscribers) impl.Receive(socket);
    if (!impl.waiting.empty()) {
      const net::PoseMessage pose = std::move(impl.waiting.front());
      impl.waiting.pop_front();
      const Clock::time_point received = Clock::now();
      try {
        impl.Process(pose, received);
      } catch (const std::exception& e) {
        // Whatever else one frame breaks (encoding its scan, say) costs that
        // frame, never the daemon.
        impl.Drop("frame " + std::to_string(pose.stamp.frame_index) + ": " + e.what());
      }
    }
    if (impl.recorder) {
      const std::int64_t written = impl.recorder->written();
      std::string error = impl.recorder->TakeError();
      std::lock_guard lock(impl.mutex);
      impl.status.recorded = written;
      if (!error.empty()) impl.status.last_error = std::move(error);
    }
    net::AnswerControlRequests(impl.control, answer);
    if (on_alive && Clock::now() - last_alive > alive_interval) {
      on_alive();
      last_alive = Clock::now();
    }
  }
  if (impl.recorder) {
    impl.recorder->Finish();
    std::lock_guard lock(impl.mutex);
    impl.status.recorded = impl.recorder->written();
  }
  std::lock_guard lock(impl.mutex);
  impl.status.state = "stopped";
}

RetargetDaemonStatus RetargetDaemon::Status() const {
  std::lock_guard lock(impl_->mutex);
  RetargetDaemonStatus s = impl_->status;
  const auto& recent = impl_->recent;
  s.fps = recent.size() > 1
              ? (recent.size() - 1) /
                    std::max(1e-9,
                             std::chrono::duration<double>(recent.back() - recent.front()).count())
              : 0.0;
  s.latency = Summarise(impl_->latency_ms);
  s.capture_latency = Summarise(impl_->capture_latency_ms);
  return s;
}

std::string RetargetDaemon::StatusJson() const {
  const RetargetDaemonStatus s = Status();
  return nlohmann::json{{"name", impl_->config.name},
                        {"state", s.state},
                        {"startup_s", s.startup_s},
                        {"fps", s.fps},
                        {"latency_ms", s.latency.median_ms},
                        {"latency_p95_ms", s.latency.p95_ms},
                        {"capture_latency_ms", s.capture_latency.median_ms},
                        {"capture_latency_p95_ms", s.capture_latency.p95_ms},
                        {"capture_latency_samples", s.capture_latency.samples},
                        {"deform_ms", s.deform_ms},
                        {"frames_in", s.frames_in},
                        {"frames_out", s.frames_out},
                        {"skipped", s.skipped},
                        {"dropped", s.dropped},
                        {"recorded", s.recorded},
                        {"last_frame_index", s.last_frame_index},
                        {"last_error", s.last_error},
                        {"scan_id", impl_->config.scan_id},
                        {"scan_vertices", s.scan_vertices},
                        {"scan_triangles", s.scan_triangles},
                        {"template_vertices", s.template_vertices}}
      .dump();
}

}  // namespace scanimate::retarget
