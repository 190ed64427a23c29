#include "scanimate/acquisition/acquire.h"

#include <yaml-cpp/yaml.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <thread>
#include <zmq.hpp>

#include "scanimate/core/error.h"
#include "scanimate/net/wire_socket.h"

namespace scanimate::acquisition {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------ config ------

class ConfigReader {
 public:
  explicit ConfigReader(fs::path file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& what) const {
    std::string where = file_.string();
    if (node.IsDefined() && node.Mark().line >= 0)
      where += ":" + std::to_string(node.Mark().line + 1);
    throw InputError(where + ": " + key + ": " + what);
  }

  // Every key of `map` must be one of `known`: a typo is an error, not a default.
  void CheckKeys(const YAML::Node& map, const std::string& prefix,
                 const std::set<std::string>& known) const {
    if (!map.IsMap()) Fail(map, prefix.empty() ? "(top level)" : prefix, "expected a map of keys");
    for (const auto& entry : map) {
      const std::string key = entry.first.as<std::string>();
      if (!known.count(key)) {
        std::string list;
        for (const std::string& k : known) {
          if (!list.empty()) list += ", ";
          list += k;
        }
        Fail(entry.first, prefix + key, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  template <typename T>
  T Get(const YAML::Node& map, const std::string& key, const std::string& prefix,
        const T& fallback) const {
    const YAML::Node node = map[key];
    if (!node) return fallback;
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      Fail(node, prefix + key, "has a value of the wrong type");
    }
  }

  template <typename T>
  T Required(const YAML::Node& map, const std::string& key, const std::string& prefix) const {
    if (!map[key]) Fail(map, prefix + key, "missing");
    return Get<T>(map, key, prefix, T{});
  }

  // Paths are relative to the config file's folder.
  fs::path Path(const YAML::Node& map, const std::string& key, const std::string& prefix) const {
    const std::string text = Get<std::string>(map, key, prefix, "");
    if (text.empty()) return {};
    const fs::path path(text);
    return path.is_absolute() ? path : file_.parent_path() / path;
  }

  const fs::path& file() const { return file_; }

 private:
  fs::path file_;
};

TriggerMode ParseTrigger(const ConfigReader& reader, const YAML::Node& node,
                         const std::string& key) {
  const std::string text = node.as<std::string>();
  for (TriggerMode mode : {TriggerMode::kFreeRun, TriggerMode::kHardware, TriggerMode::kSoftware}) {
    if (TriggerModeName(mode) == text) return mode;
  }
  reader.Fail(node, key, "'" + text + "' is not free_run, hardware or software");
}

AcquireCameraConfig ReadCamera(const ConfigReader& reader, const YAML::Node& node, int index) {
  const std::string prefix = "cameras[" + std::to_string(index) + "].";
  reader.CheckKeys(
      node, prefix,
      {"name", "uri", "rig_index", "background", "exposure_us", "gain_db", "frame_rate", "width",
       "height", "pixel_format", "trigger", "trigger_line", "ptp", "debayer", "packet_resend"});
  AcquireCameraConfig camera;
  camera.name = reader.Required<std::string>(node, "name", prefix);
  camera.uri = reader.Required<std::string>(node, "uri", prefix);
  camera.rig_index = reader.Get<int>(node, "rig_index", prefix, index);
  if (camera.rig_index < 0 || camera.rig_index > 255)
    reader.Fail(node["rig_index"], prefix + "rig_index", "must be in 0..255");
  camera.background = reader.Path(node, "background", prefix);
  if (camera.background.empty())
    reader.Fail(node, prefix + "background", "missing (the empty studio plate, PNG)");
  CameraSettings& s = camera.settings;
  if (node["exposure_us"]) s.exposure_us = reader.Get<double>(node, "exposure_us", prefix, 0);
  if (node["gain_db"]) s.gain_db = reader.Get<double>(node, "gain_db", prefix, 0);
  if (node["frame_rate"]) s.frame_rate = reader.Get<double>(node, "frame_rate", prefix, 0);
  if (node["width"]) s.width = reader.Get<int>(node, "width", prefix, 0);
  if (node["height"]) s.height = reader.Get<int>(node, "height", prefix, 0);
  s.pixel_format = reader.Get<std::string>(node, "pixel_format", prefix, s.pixel_format);
  if (node["trigger"]) s.trigger = ParseTrigger(reader, node["trigger"], prefix + "trigger");
  s.trigger_line = reader.Get<std::string>(node, "trigger_line", prefix, s.trigger_line);
  s.ptp = reader.Get<bool>(node, "ptp", prefix, s.ptp);
  s.debayer = reader.Get<bool>(node, "debayer", prefix, true);
  if (!s.debayer)
    reader.Fail(node["debayer"], prefix + "debayer",
                "silhouettes need colour frames: must be true");
  s.packet_resend = reader.Get<bool>(node, "packet_resend", prefix, s.packet_resend);
  std::string why;
  if (!s.IsValid(&why)) reader.Fail(node, prefix.substr(0, prefix.size() - 1), why);
  return camera;
}

SilhouetteMethod ParseMethod(const ConfigReader& reader, const YAML::Node& node,
                             const std::string& key) {
  const std::string text = node.as<std::string>();
  if (text == "chromaticity") return SilhouetteMethod::kChromaticity;
  if (text == "mog2") return SilhouetteMethod::kMog2;
  if (text == "knn") return SilhouetteMethod::kKnn;
  reader.Fail(node, key, "'" + text + "' is not chromaticity, mog2 or knn");
}

}  // namespace

AcquireConfig ReadAcquireConfig(const fs::path& file) {
  const ConfigReader reader(file);
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw InputError(file.string() + ": missing or unreadable");
  } catch (const YAML::Exception& e) {
    throw InputError(file.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  reader.CheckKeys(root, "",
                   {"host", "publish", "control", "security", "silhouette", "preview",
                    "watchdog_interval_s", "cameras"});
  AcquireConfig config;
  config.source = file;
  config.host = reader.Get<std::string>(root, "host", "", config.host);
  config.publish = reader.Get<std::string>(root, "publish", "", config.publish);
  config.control = reader.Get<std::string>(root, "control", "", config.control);
  if (const YAML::Node security = root["security"]) {
    reader.CheckKeys(security, "security.", {"mode", "secret_key", "authorised_keys"});
    if (security["mode"]) {
      config.security.mode = net::ParseSecurityMode(security["mode"].as<std::string>(),
                                                    file.string() + ": security.mode");
    }
    config.security.secret_key_file = reader.Path(security, "secret_key", "security.");
    config.security.authorised_keys_folder = reader.Path(security, "authorised_keys", "security.");
  }
  std::string why;
  if (!config.security.IsValid(&why)) reader.Fail(root["security"], "security", why);
  for (const std::string& endpoint : {config.publish, config.control}) {
    if (net::Resolve(endpoint, config.security.mode) == net::SecurityMode::kCurve &&
        config.security.secret_key_file.empty()) {
      reader.Fail(root["security"], "security.secret_key",
                  "needed: " + endpoint +
                      " is not loopback, so CURVE is on (set security.mode: none to opt out)");
    }
  }
  if (const YAML::Node silhouette = root["silhouette"]) {
    reader.CheckKeys(silhouette, "silhouette.", {"method", "mask_encoding"});
    if (silhouette["method"]) {
      config.silhouette.method = ParseMethod(reader, silhouette["method"], "silhouette.method");
    }
    if (const YAML::Node encoding = silhouette["mask_encoding"]) {
      const std::string text = encoding.as<std::string>();
      if (text == "rle") {
        config.mask_encoding = net::MaskEncoding::kRle;
      } else if (text == "png") {
        config.mask_encoding = net::MaskEncoding::kPng;
      } else {
        reader.Fail(encoding, "silhouette.mask_encoding", "'" + text + "' is not rle or png");
      }
    }
  }
  if (const YAML::Node preview = root["preview"]) {
    reader.CheckKeys(preview, "preview.", {"max_side", "quality"});
    config.preview_max_side = reader.Get<int>(preview, "max_side", "preview.", 0);
    config.preview_quality = reader.Get<int>(preview, "quality", "preview.", 75);
    if (config.preview_max_side < 0 || config.preview_max_side > 4096) {
      reader.Fail(preview["max_side"], "preview.max_side", "must be in 0..4096");
    }
    if (config.preview_quality < 1 || config.preview_quality > 100) {
      reader.Fail(preview["quality"], "preview.quality", "must be in 1..100");
    }
  }
  config.watchdog_interval_s =
      reader.Get<double>(root, "watchdog_interval_s", "", config.watchdog_interval_s);
  if (!(config.watchdog_interval_s > 0 && config.watchdog_interval_s < 3600)) {
    reader.Fail(root["watchdog_interval_s"], "watchdog_interval_s", "must be in (0, 3600)");
  }
  const YAML::Node cameras = root["cameras"];
  if (!cameras) reader.Fail(root, "cameras", "missing (a list of the cameras of this host)");
  if (!cameras.IsSequence() || cameras.size() == 0)
    reader.Fail(cameras, "cameras", "expected a non-empty list");
  std::set<std::string> names;
  std::set<int> indices;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    AcquireCameraConfig camera = ReadCamera(reader, cameras[i], static_cast<int>(i));
    const std::string key = "cameras[" + std::to_string(i) + "]";
    if (!names.insert(camera.name).second)
      reader.Fail(cameras[i]["name"], key + ".name", "'" + camera.name + "' appears twice");
    if (!indices.insert(camera.rig_index).second) {
      reader.Fail(cameras[i], key + ".rig_index",
                  std::to_string(camera.rig_index) + " appears twice");
    }
    config.cameras.push_back(std::move(camera));
  }
  if (!config.silhouette.IsValid(&why)) reader.Fail(root["silhouette"], "silhouette", why);
  return config;
}

// ------------------------------------------------------------ daemon ------

struct AcquireDaemon::Impl {
  struct Outgoing {
    net::WireMessage message;
    int camera;
    Clock::time_point grabbed;
  };
  struct Camera {
    AcquireCameraConfig config;
    std::unique_ptr<CameraSource> source;
    std::unique_ptr<SilhouetteExtractor> extractor;
    std::thread thread;
    // Guarded by `mutex` of the Impl.
    std::int64_t published = 0;
    std::int64_t extraction_failures = 0;
    double latency_ms = 0;
    std::deque<Clock::time_point> recent;  // publish times of the last 2 s
  };

  AcquireConfig config;
  zmq::context_t context{1};
  std::unique_ptr<net::CurveAuthenticator> authenticator;
  zmq::socket_t publisher{context, zmq::socket_type::pub};
  zmq::socket_t control{context, zmq::socket_type::rep};
  std::vector<std::unique_ptr<Camera>> cameras;

  mutable std::mutex mutex;
  std::condition_variable queued;
  std::deque<Outgoing> queue;
  static constexpr std::size_t kMaxQueue = 256;  // beyond this a slow network drops oldest

  void Bind(zmq::socket_t& socket, const std::string& endpoint) {
    net::ApplySecurity(socket, net::SocketRole::kServer, endpoint, config.security,
                       authenticator.get());
    try {
      socket.bind(endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.source.string() + ": cannot bind " + endpoint + ": " + e.what());
    }
  }

  // One camera: grab, extract, encode, hand to the publishing thread.
  void CaptureLoop(Camera& camera, const std::atomic<bool>& stop) {
    CameraFrame frame;
    cv::Mat mask;
    std::uint64_t sequence = 0;
    while (!stop.load()) {
      if (!camera.source->Grab(&frame, std::chrono::milliseconds(200))) continue;
      const Clock::time_point grabbed = Clock::now();
      // A monochrome camera (Mono8) is segmented as grey colour.
      if (frame.image.type() == CV_8UC1) cv::cvtColor(frame.image, frame.image, cv::COLOR_GRAY2BGR);
      net::SilhouetteMessage message;
      if (frame.image.type() != CV_8UC3 || !camera.extractor->Extract(frame.image, &mask)) {
        std::lock_guard lock(mutex);
        ++camera.extraction_failures;
        continue;
      }
      message.envelope.sender = config.host + "/" + camera.config.name;
      message.envelope.sequence = sequence++;
      message.camera = camera.config.rig_index;
      message.camera_name = camera.config.name;
      message.stamp = frame.stamp;
      message.mask = mask;
      if (cv::mean(frame.image)[0] < 2.0) message.flags |= net::kFlagDark;
      if (config.preview_max_side > 0) {
        net::SetPreview(frame.image, config.preview_max_side, config.preview_quality, &message);
      }
      Outgoing outgoing{net::EncodeSilhouette(message, config.mask_encoding),
                        camera.config.rig_index, grabbed};
      std::lock_guard lock(mutex);
      if (queue.size() >= kMaxQueue) queue.pop_front();
      queue.push_back(std::move(outgoing));
      queued.notify_one();
    }
  }

  Camera* ByRigIndex(int rig_index) {
    for (auto& camera : cameras) {
      if (camera->config.rig_index == rig_index) return camera.get();
    }
    return nullptr;
  }

  void Publish(Outgoing&& outgoing) {
    const int rig_index = outgoing.camera;
    const Clock::time_point grabbed = outgoing.grabbed;
    net::SendMessage(publisher, std::move(outgoing.message));
    const Clock::time_point now = Clock::now();
    std::lock_guard lock(mutex);
    Camera* camera = ByRigIndex(rig_index);
    ++camera->published;
    camera->latency_ms = std::chrono::duration<double, std::milli>(now - grabbed).count();
    camera->recent.push_back(now);
    while (!camera->recent.empty() && now - camera->recent.front() > std::chrono::seconds(2))
      camera->recent.pop_front();
  }
};

AcquireDaemon::AcquireDaemon(const AcquireConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  if (!config.security.authorised_keys_folder.empty()) {
    impl_->authenticator = std::make_unique<net::CurveAuthenticator>(
        impl_->context, net::ReadAuthorisedKeys(config.security.authorised_keys_folder));
  }
  for (const AcquireCameraConfig& camera_config : config.cameras) {
    auto camera = std::make_unique<Impl::Camera>();
    camera->config = camera_config;
    const cv::Mat plate = cv::imread(camera_config.background.string(), cv::IMREAD_COLOR);
    if (plate.empty()) {
      throw InputError(config.source.string() + ": camera " + camera_config.name + ": background " +
                       camera_config.background.string() + " is missing or not an image");
    }
    camera->extractor = std::make_unique<SilhouetteExtractor>(plate, config.silhouette);
    camera->source = OpenCamera(camera_config.uri, camera_config.rig_index);
    const SettingsResult result = camera->source->Configure(camera_config.settings);
    if (result.status == SettingsResult::Status::kInvalid) {
      throw InputError(config.source.string() + ": camera " + camera_config.name + " (" +
                       camera_config.uri + "): " + result.Summary());
    }
    impl_->cameras.push_back(std::move(camera));
  }
  impl_->publisher.set(zmq::sockopt::sndhwm, 1000);
  impl_->publisher.set(zmq::sockopt::linger, 0);
  impl_->control.set(zmq::sockopt::linger, 0);
  impl_->Bind(impl_->publisher, config.publish);
  impl_->Bind(impl_->control, config.control);
}

AcquireDaemon::~AcquireDaemon() {
  for (auto& camera : impl_->cameras) {
    if (camera->thread.joinable()) camera->thread.join();
  }
}

std::string AcquireDaemon::publish_endpoint() const {
  return impl_->publisher.get(zmq::sockopt::last_endpoint);
}
std::string AcquireDaemon::control_endpoint() const {
  return impl_->control.get(zmq::sockopt::last_endpoint);
}

void AcquireDaemon::Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready,
                        const std::function<void()>& on_alive) {
  Impl& impl = *impl_;
  for (auto& camera : impl.cameras) camera->source->Start();
  for (auto& camera : impl.cameras) {
    Impl::Camera* c = camera.get();
    c->thread = std::thread([&impl, c, &stop] { impl.CaptureLoop(*c, stop); });
  }
  if (on_ready) on_ready();
  Clock::time_point last_alive = Clock::now();
  const auto alive_interval = std::chrono::duration<double>(impl.config.watchdog_interval_s);
  while (!stop.load()) {
    // Publish what the cameras produced (sockets live on this thread only).
    std::deque<Impl::Outgoing> batch;
    {
      std::unique_lock lock(impl.mutex);
      impl.queued.wait_for(lock, std::chrono::milliseconds(5), [&] { return !impl.queue.empty(); });
      batch.swap(impl.queue);
    }
    for (Impl::Outgoing& outgoing : batch) impl.Publish(std::move(outgoing));
    // Answer control requests.
    zmq::pollitem_t items[] = {{impl.control.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(0));
    if (items[0].revents & ZMQ_POLLIN) {
      zmq::message_t request;
      if (impl.control.recv(request, zmq::recv_flags::dontwait)) {
        const std::string text = request.to_string();
        const std::string reply =
            text == "status" ? StatusJson()
                             : nlohmann::json{{"error", "unknown request '" + text + "'"}}.dump();
        impl.control.send(zmq::buffer(reply), zmq::send_flags::none);
      }
    }
    if (on_alive && Clock::now() - last_alive > alive_interval) {
      on_alive();
      last_alive = Clock::now();
    }
  }
  for (auto& camera : impl.cameras) {
    if (camera->thread.joinable()) camera->thread.join();
  }
  for (auto& camera : impl.cameras) camera->source->Stop();
}

std::vector<CameraStatus> AcquireDaemon::Status() const {
  std::vector<CameraStatus> status;
  std::lock_guard lock(impl_->mutex);
  for (const auto& camera : impl_->cameras) {
    CameraStatus s;
    s.name = camera->config.name;
    s.uri = camera->config.uri;
    s.state = camera->source->state();
    s.camera = camera->source->statistics();
    s.published = camera->published;
    s.extraction_failures = camera->extraction_failures;
    s.fps = camera->recent.size() > 1
                ? (camera->recent.size() - 1) /
                      std::max(1e-9, std::chrono::duration<double>(camera->recent.back() -
                                                                   camera->recent.front())
                                         .count())
                : 0.0;
    s.latency_ms = camera->latency_ms;
    status.push_back(s);
  }
  return status;
}

std::string AcquireDaemon::StatusJson() const {
  nlohmann::json cameras = nlohmann::json::array();
  for (const CameraStatus& s : Status()) {
    cameras.push_back({{"name", s.name},
                       {"uri", s.uri},
                       {"state", std::string(CameraStateName(s.state))},
                       {"fps", s.fps},
                       {"frames", s.camera.frames},
                       {"drops", s.camera.dropped},
                       {"reconnects", s.camera.reconnects},
                       {"published", s.published},
                       {"extraction_failures", s.extraction_failures},
                       {"latency_ms", s.latency_ms},
                       {"last_error", s.camera.last_error}});
  }
  return nlohmann::json{{"host", impl_->config.host}, {"cameras", cameras}}.dump();
}

}  // namespace scanimate::acquisition
