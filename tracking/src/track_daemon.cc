#include "scanimate/tracking/track_daemon.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <zmq.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "scanimate/net/daemon_sockets.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "tracker_state_file.h"

namespace scanimate::tracking {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// Without skip_when_behind, the frame sets waiting for the tracker: 10 s at
// 25 fps (8 masks each); beyond it the oldest are skipped.
constexpr std::size_t kMaxWaitingSets = 250;

std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

std::string ReadEndpoint(const ConfigNode& node, bool bind) {
  const std::string endpoint = node.AsString();
  std::string why;
  if (!net::IsValidEndpoint(endpoint, bind, &why)) node.Fail(why);
  return endpoint;
}

// A bound endpoint with its default when the key is absent.
std::string ReadBindEndpoint(const ConfigNode& root, const std::string& key,
                             const std::string& fallback) {
  return root.Has(key) ? ReadEndpoint(root[key], true) : fallback;
}

}  // namespace

std::string JoinEndpoints(const std::vector<std::string>& endpoints) {
  std::string text;
  for (const std::string& endpoint : endpoints) text += (text.empty() ? "" : ", ") + endpoint;
  return text;
}

TrackDaemonConfig ReadTrackDaemonConfig(const fs::path& file) {
  const ConfigNode root = LoadConfig(file);
  root.CheckKeys({"name", "subscribe", "publish", "control", "security", "calibration", "shape",
                  "shape_frames", "send_vertices", "skip_when_behind", "sync", "tracker",
                  "watchdog_interval_s", "state_file"});
  TrackDaemonConfig config;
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
  const bool wildcard_port = config.publish.ends_with(":*");
  if (config.publish == config.control && !wildcard_port)
    root["control"].Fail("the same endpoint as publish");

  const ConfigNode security = root["security"];
  if (security.defined()) {
    security.CheckKeys({"mode", "secret_key", "authorised_keys", "server_key"});
    if (security.Has("mode")) {
      config.security.mode =
          ParseChoice<net::SecurityMode>(security["mode"], {{"auto", net::SecurityMode::kAuto},
                                                            {"none", net::SecurityMode::kNone},
                                                            {"curve", net::SecurityMode::kCurve}});
    }
    config.security.secret_key_file = security.Path("secret_key");
    config.security.authorised_keys_folder = security.Path("authorised_keys");
    config.security.server_public_key_file = security.Path("server_key");
  }
  auto reason = [&config](const std::string& endpoint) {
    return config.security.mode == net::SecurityMode::kCurve
               ? std::string("needed for security.mode curve")
               : "needed: " + endpoint +
                     " is not loopback, so CURVE is on (set security.mode: none to opt out)";
  };
  // Our bound sockets are CURVE servers; the subscriptions CURVE clients.
  for (const std::string& endpoint : {config.publish, config.control}) {
    if (net::Resolve(endpoint, config.security.mode) != net::SecurityMode::kCurve) continue;
    if (config.security.secret_key_file.empty()) security.FailKey("secret_key", reason(endpoint));
    if (config.security.authorised_keys_folder.empty())
      security.FailKey("authorised_keys", reason(endpoint));
  }
  for (const std::string& endpoint : config.subscribe) {
    if (net::Resolve(endpoint, config.security.mode) != net::SecurityMode::kCurve) continue;
    if (config.security.secret_key_file.empty()) security.FailKey("secret_key", reason(endpoint));
    if (config.security.server_public_key_file.empty())
      security.FailKey("server_key", reason(endpoint));
  }

  if (!root.Has("calibration")) root.FailKey("calibration", "missing (the rig's calibration.yaml)");
  // Read (and checked) when the daemon starts.
  config.calibration = root.Path("calibration");
  config.shape = root.Path("shape");
  config.shape_frames =
      static_cast<int>(root.Integer("shape_frames", config.shape_frames, 1, 10000));
  config.send_vertices = root.Bool("send_vertices", config.send_vertices);
  config.skip_when_behind = root.Bool("skip_when_behind", config.skip_when_behind);

  if (const ConfigNode sync = root["sync"]; sync.defined()) {
    sync.CheckKeys({"mode", "fps", "tolerance_fraction", "deadline_periods"});
    using Mode = sync::SyncOptions::Mode;
    if (sync.Has("mode")) {
      config.sync.mode =
          ParseChoice<Mode>(sync["mode"], {{"host_timestamps", Mode::kHostTimestamps},
                                           {"device_timestamps", Mode::kDeviceTimestamps}});
    }
    config.sync.fps = sync.Number("fps", config.sync.fps, 0.1, 1000);
    config.sync.tolerance_fraction =
        sync.Number("tolerance_fraction", config.sync.tolerance_fraction, 0.001, 0.499);
    config.sync.deadline_periods =
        sync.Number("deadline_periods", config.sync.deadline_periods, 0.01, 1000);
  }
  config.tracker.frame_budget_ms = 1000.0 / config.sync.fps;
  if (const ConfigNode tracker = root["tracker"]; tracker.defined()) {
    tracker.CheckKeys({"max_iterations", "frame_budget_ms", "lost_iou", "threads"});
    TrackerOptions& t = config.tracker;
    t.max_iterations =
        static_cast<int>(tracker.Integer("max_iterations", t.max_iterations, 1, 10000));
    t.frame_budget_ms = tracker.Number("frame_budget_ms", t.frame_budget_ms, 0, 60000);
    t.lost_iou = tracker.Number("lost_iou", t.lost_iou, 0, 1);
    t.threads = static_cast<int>(tracker.Integer("threads", t.threads, 1, 256));
    std::string why;
    if (!t.IsValid(&why)) tracker.Fail(why);
  }
  config.watchdog_interval_s =
      root.Number("watchdog_interval_s", config.watchdog_interval_s, 0.01, 3599);
  config.state_file = root.Path("state_file");
  return config;
}

// ------------------------------------------------------------ daemon ------

struct TrackDaemon::Impl {
  TrackDaemonConfig config;
  Calibration calibration;
  std::optional<PerformerShape> shape;
  std::optional<Tracker> tracker;
  std::optional<sync::FrameSetAssembler> assembler;

  zmq::context_t context{1};
  std::unique_ptr<net::CurveAuthenticator> authenticator;
  zmq::socket_t publisher{context, zmq::socket_type::pub};
  zmq::socket_t control{context, zmq::socket_type::router};
  std::vector<zmq::socket_t> subscribers;

  // Silhouettes waiting in the assembler, by payload id, with their local
  // arrival (those never emitted, late or duplicate, expire).
  struct Pending {
    cv::Mat mask;
    FrameStamp stamp;
    std::int64_t arrived_ns = 0;
  };
  std::map<std::uint64_t, Pending> pending;
  std::uint64_t next_payload = 0;
  // The capture hosts' clock minus ours: the largest (host stamp - arrival)
  // seen, slowly forgotten so a drifting host clock is followed.
  std::optional<double> host_offset_ns;
  std::int64_t last_offset_update_ns = 0;
  std::vector<TrackingFrame> shape_frames;  // while fitting the shape
  std::uint64_t pose_sequence = 0;
  net::DecodeStats decode_stats;

  mutable std::mutex mutex;  // guards status and recent
  TrackDaemonStatus status;
  std::deque<Clock::time_point> recent;  // publish times of the last 2 s
  bool state_write_failed = false;       // reported once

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
    ++status.dropped_messages;
    status.last_error = why;
  }

  std::int64_t HostNow() const {
    return SteadyNs() + static_cast<std::int64_t>(host_offset_ns.value_or(0.0));
  }

  // Reads up to a turn's worth of what waits on `socket`; true when nothing
  // more is waiting (so no set is emitted short of a member still queued).
  bool Receive(zmq::socket_t& socket) {
    for (int received = 0; received < 256; ++received) {
      net::WireMessage message;
      if (!net::ReceiveMessage(socket, &message, zmq::recv_flags::dontwait)) return true;
      net::DecodeError error;
      std::optional<net::SilhouetteMessage> sil = net::DecodeSilhouette(net::View(message), &error);
      if (!sil) {
        decode_stats.CountDropped(error);
        Drop("sil message: " + error.message);
        continue;
      }
      decode_stats.CountDecoded();
      const int num_cameras = static_cast<int>(calibration.cameras.size());
      if (sil->camera < 0 || sil->camera >= num_cameras) {
        Drop("sil message from " + sil->envelope.sender + ": camera " +
             std::to_string(sil->camera) + " is not in the calibration (" +
             std::to_string(num_cameras) + " cameras)");
        continue;
      }
      const CameraIntrinsics& k = calibration.cameras[sil->camera].intrinsics;
      if (sil->mask.cols != k.width || sil->mask.rows != k.height) {
        Drop("sil message from " + sil->envelope.sender + ": mask " +
             std::to_string(sil->mask.cols) + "x" + std::to_string(sil->mask.rows) + ", camera " +
             std::to_string(sil->camera) + " is " + std::to_string(k.width) + "x" +
             std::to_string(k.height) + " in the calibration");
        continue;
      }
      const std::int64_t now = SteadyNs();
      const double sample = static_cast<double>(sil->stamp.host_timestamp_ns - now);
      // Forget 1 ms a second, so a host clock running slow is followed.
      const double forgotten =
          host_offset_ns ? *host_offset_ns - 1e-3 * (now - last_offset_update_ns) : sample;
      host_offset_ns = std::max(sample, forgotten);
      last_offset_update_ns = now;
      {
        std::lock_guard lock(mutex);
        ++status.messages;
      }
      const std::uint64_t id = next_payload++;
      pending[id] = Pending{std::move(sil->mask), sil->stamp, now};
      try {
        assembler->Push({sil->camera, sil->stamp, id}, HostNow());
      } catch (const InputError& e) {
        pending.erase(id);
        Drop(e.what());
      }
    }
    return false;
  }

  void ExpirePending() {
    const std::int64_t horizon = SteadyNs() - 5'000'000'000;
    for (auto it = pending.begin(); it != pending.end();) {
      it = it->second.arrived_ns < horizon ? pending.erase(it) : std::next(it);
    }
  }

  // A set the assembler emitted, its masks taken out of `pending`.
  struct ReadySet {
    TrackingFrame frame;
    FrameStamp stamp;
    std::int64_t newest_host_ns = 0;
    std::uint64_t sequence = 0;
    bool complete = false;
  };
  std::deque<ReadySet> ready;  // oldest first

  ReadySet Take(const sync::FrameSet& set) {
    ReadySet out;
    out.sequence = set.sequence;
    out.complete = set.complete;
    bool first = true;
    for (const auto& member : set.members) {
      cv::Mat mask;
      if (member) {
        auto it = pending.find(member->payload_id);
        if (it != pending.end()) {
          mask = std::move(it->second.mask);
          pending.erase(it);
        }
        if (first) out.stamp = member->stamp;
        first = false;
        out.newest_host_ns = std::max(out.newest_host_ns, member->stamp.host_timestamp_ns);
      }
      out.frame.masks.push_back(std::move(mask));
    }
    out.frame.frame_index = out.stamp.frame_index;
    return out;
  }

  // Queues the emitted sets. Live, only the newest is kept and the older
  // ones are skipped (counted), so the tracker never falls behind the rig;
  // without skip_when_behind every set is kept, up to kMaxWaitingSets.
  void Queue(const std::vector<sync::FrameSet>& sets) {
    for (const sync::FrameSet& set : sets) ready.push_back(Take(set));
    const std::size_t keep = config.skip_when_behind ? 1 : kMaxWaitingSets;
    std::int64_t skipped = 0;
    while (ready.size() > keep) {
      ready.pop_front();
      ++skipped;
    }
    if (skipped == 0) return;
    std::lock_guard lock(mutex);
    status.skipped_sets += skipped;
    status.frame_sets += skipped;
    if (!config.skip_when_behind)
      status.last_error = "more than " + std::to_string(kMaxWaitingSets) +
                          " frame sets waiting: the oldest skipped";
  }

  void Process(ReadySet&& set) {
    TrackingFrame& frame = set.frame;
    {
      std::lock_guard lock(mutex);
      ++status.frame_sets;
      if (!set.complete) ++status.incomplete_sets;
    }
    if (!tracker) {
      FitShape(std::move(frame));
      return;
    }
    FrameReport report;
    try {
      report = tracker->Track(frame);
    } catch (const std::exception& e) {
      // One bad frame set costs that frame, never the daemon.
      tracker->Reset();
      std::lock_guard lock(mutex);
      ++status.lost_frames;
      status.last_error = "frame " + std::to_string(frame.frame_index) + ": " + e.what();
      return;
    }
    net::PoseMessage pose;
    pose.envelope.sender = config.name;
    pose.envelope.sequence = pose_sequence++;
    pose.stamp = set.stamp;
    pose.parameters.assign(report.pose.data(), report.pose.data() + kNumDofs);
    if (config.send_vertices) pose.vertices = tracker->body().Pose(report.pose).cast<float>();
    net::SendMessage(publisher, net::EncodePose(pose), zmq::send_flags::dontwait);
    SaveState();

    const Clock::time_point now = Clock::now();
    std::lock_guard lock(mutex);
    ++status.published;
    status.lost_frames += report.lost;
    status.recovered += report.recovered;
    status.late_frames += report.late;
    status.views_used = report.views_used;
    double sum = 0, lowest = 1;
    int used = 0;
    for (double iou : report.iou) {
      if (std::isnan(iou)) continue;
      sum += iou;
      lowest = std::min(lowest, iou);
      ++used;
    }
    status.mean_iou = used > 0 ? sum / used : 0.0;
    status.min_iou = used > 0 ? lowest : 0.0;
    status.latency_ms = static_cast<double>(HostNow() - set.newest_host_ns) * 1e-6;
    recent.push_back(now);
    while (!recent.empty() && now - recent.front() > std::chrono::seconds(2)) recent.pop_front();
  }

  // The tracker's recent poses for a restarted daemon (state_file). A
  // failed write is reported once in the status and never stops tracking.
  void SaveState() {
    if (config.state_file.empty()) return;
    try {
      WriteTrackerStateFile(config.state_file, tracker->State(), RealtimeNs());
      state_write_failed = false;
    } catch (const std::exception& e) {
      if (state_write_failed) return;
      state_write_failed = true;
      std::lock_guard lock(mutex);
      status.last_error = std::string("state_file: ") + e.what();
    }
  }

  // At start: go on from the state a daemon before this one left.
  void ResumeFromState() {
    if (config.state_file.empty() || !tracker) return;
    std::string why;
    std::int64_t written_ns = 0;
    const std::optional<TrackerState> state =
        ReadTrackerStateFile(config.state_file, &written_ns, &why);
    const double age_s = static_cast<double>(RealtimeNs() - written_ns) * 1e-9;
    char text[160];
    if (state && state->empty()) {
      why = "no poses (tracking was lost)";
    } else if (state && !(age_s >= 0 && age_s <= TrackDaemonConfig::kResumeWithinSeconds)) {
      std::snprintf(text, sizeof text, "%.1f s old", age_s);
      why = text;
    } else if (state) {
      tracker->Resume(*state);
      std::snprintf(text, sizeof text, ": frame %lld, %.2f s old",
                    static_cast<long long>(state->frames.back()), age_s);
      status.resume = "resumed from " + config.state_file.string() + text;
      return;
    }
    status.resume = config.state_file.string() + ": " + why + "; a global search first";
  }

  void FitShape(TrackingFrame&& frame) {
    shape_frames.push_back(std::move(frame));
    if (static_cast<int>(shape_frames.size()) < config.shape_frames) return;
    try {
      shape = FitPerformerShape(calibration, shape_frames);
      tracker.emplace(calibration, *shape, config.tracker);
      std::lock_guard lock(mutex);
      status.state = "tracking";
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex);
      status.last_error = std::string("shape fit: ") + e.what() + " (trying again)";
    }
    shape_frames.clear();
  }
};

TrackDaemon::TrackDaemon(const TrackDaemonConfig& config) : impl_(std::make_unique<Impl>()) {
  Impl& impl = *impl_;
  impl.config = config;
  impl.calibration = ReadCalibration(config.calibration);
  if (impl.calibration.cameras.empty())
    throw InputError(config.calibration.string() + ": no cameras");
  sync::SyncOptions sync_options = config.sync;
  sync_options.num_cameras = static_cast<int>(impl.calibration.cameras.size());
  impl.assembler.emplace(sync_options);
  if (!config.shape.empty()) {
    impl.shape = ReadPerformerShape(config.shape);
    impl.tracker.emplace(impl.calibration, *impl.shape, config.tracker);
    impl.ResumeFromState();
  } else {
    // Validated now, used once the shape is fitted.
    std::string why;
    if (!config.tracker.IsValid(&why))
      throw InputError(config.source.string() + ": tracker: " + why);
  }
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
    socket.set(zmq::sockopt::subscribe, "sil");
    try {
      socket.connect(endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.source.string() + ": cannot connect " + endpoint + ": " + e.what());
    }
  }
}

TrackDaemon::~TrackDaemon() = default;

std::string TrackDaemon::publish_endpoint() const {
  return impl_->publisher.get(zmq::sockopt::last_endpoint);
}
std::string TrackDaemon::control_endpoint() const {
  return impl_->control.get(zmq::sockopt::last_endpoint);
}

void TrackDaemon::Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready,
                      const std::function<void()>& on_alive) {
  Impl& impl = *impl_;
  {
    std::lock_guard lock(impl.mutex);
    impl.status.state = impl.tracker ? "tracking" : "fitting_shape";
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
      // No wait while frame sets are queued for the tracker.
      zmq::poll(items, std::chrono::milliseconds(impl.ready.empty() ? 5 : 0));
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      continue;  // a signal (SIGTERM sets `stop`)
    }
    bool drained = true;
    for (zmq::socket_t& socket : impl.subscribers) drained = impl.Receive(socket) && drained;
    if (drained) impl.Queue(impl.assembler->Poll(impl.HostNow()));
    if (!impl.ready.empty()) {
      Impl::ReadySet set = std::move(impl.ready.front());
      impl.ready.pop_front();
      const std::uint64_t sequence = set.sequence;
      try {
        impl.Process(std::move(set));
      } catch (const std::exception& e) {
        // Whatever else one frame set breaks (encoding its pose, say)
        // costs that frame, never the daemon.
        std::lock_guard lock(impl.mutex);
        ++impl.status.lost_frames;
        impl.status.last_error =
            std::string("frame set ") + std::to_string(sequence) + ": " + e.what();
      }
    }
    impl.ExpirePending();
    net::AnswerControlRequests(impl.control, answer);
    if (on_alive && Clock::now() - last_alive > alive_interval) {
      on_alive();
      last_alive = Clock::now();
    }
  }
}

TrackDaemonStatus TrackDaemon::Status() const {
  std::lock_guard lock(impl_->mutex);
  TrackDaemonStatus s = impl_->status;
  const auto& recent = impl_->recent;
  s.fps = recent.size() > 1
              ? (recent.size() - 1) /
                    std::max(1e-9,
                             std::chrono::duration<double>(recent.back() - recent.front()).count())
              : 0.0;
  return s;
}

std::string TrackDaemon::StatusJson() const {
  const TrackDaemonStatus s = Status();
  return nlohmann::json{{"name", impl_->config.name},
                        {"state", s.state},
                        {"fps", s.fps},
                        {"latency_ms", s.latency_ms},
                        {"iou", s.mean_iou},
                        {"min_iou", s.min_iou},
                        {"views_used", s.views_used},
                        {"messages", s.messages},
                        {"dropped_messages", s.dropped_messages},
                        {"frame_sets", s.frame_sets},
                        {"incomplete_sets", s.incomplete_sets},
                        {"skipped_sets", s.skipped_sets},
                        {"published", s.published},
                        {"lost_frames", s.lost_frames},
                        {"recovered", s.recovered},
                        {"late_frames", s.late_frames},
                        {"last_error", s.last_error},
                        {"resume", s.resume}}
      .dump();
}

}  // namespace scanimate::tracking
