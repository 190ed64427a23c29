#include "scanimate/acquisition/acquire.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <thread>
#include <zmq.hpp>

#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/net/daemon_sockets.h"
#include "scanimate/net/wire_socket.h"

namespace scanimate::acquisition {
namespace {

using Clock = std::chrono::steady_clock;
// How often a camera whose stream has ended is asked again.
constexpr std::chrono::milliseconds kEndedPause(50);

}  // namespace

struct AcquireDaemon::Impl {
  struct Outgoing {
    net::WireMessage message;
    int camera;
    Clock::time_point grabbed;
  };
  struct Camera {
    int index = 0;  // in the config's cameras list
    AcquireCameraConfig config;
    std::unique_ptr<CameraSource> source;
    std::unique_ptr<SilhouetteExtractor> extractor;
    cv::Size plate_size;
    std::optional<CameraFrame> first;  // grabbed by the start-up check
    std::thread thread;
    // Guarded by `mutex` of the Impl.
    std::int64_t published = 0;
    std::int64_t extraction_failures = 0;
    std::int64_t grab_failures = 0;  // frames that threw (a damaged replay frame, a backend fault)
    bool failing = false;            // the latest frame threw; cleared by the next one
    std::string last_error;          // the daemon's own record of this camera's last failure
    double latency_ms = 0;
    std::deque<Clock::time_point> recent;  // publish times of the last 2 s
  };

  const AcquireDaemon* self = nullptr;
  AcquireConfig config;
  zmq::context_t context{1};
  std::unique_ptr<net::CurveAuthenticator> authenticator;
  zmq::socket_t publisher{context, zmq::socket_type::pub};
  // ROUTER, not REP: a REP socket's strict receive/send turn-taking breaks
  // on garbage from a peer (it stalled, or failed with EFSM); a ROUTER
  // answers each request under its own envelope and drops what is not one.
  zmq::socket_t control{context, zmq::socket_type::router};
  std::vector<std::unique_ptr<Camera>> cameras;

  mutable std::mutex mutex;
  std::condition_variable queued;
  std::deque<Outgoing> queue;
  static constexpr std::size_t kMaxQueue = 256;  // beyond this a slow network drops oldest

  void Bind(zmq::socket_t& socket, const std::string& endpoint) {
    // ZeroMQ binds IPv6 addresses ("tcp://[::1]:5550") only when told to.
    if (endpoint.find("://[") != std::string::npos) socket.set(zmq::sockopt::ipv6, 1);
    net::ApplySecurity(socket, net::SocketRole::kServer, endpoint, config.security,
                       authenticator.get());
    try {
      socket.bind(endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.source.string() + ": cannot bind " + endpoint + ": " + e.what());
    }
  }

  // One camera: grab, extract, encode, hand to the publishing thread.
  // A camera's failure is that camera's state, never the process's. Backends
  // report theirs as Grab's result and their statistics; whatever still
  // throws (the extractor, a backend breaking the no-throw contract) is
  // recorded as this camera's last_error, and the loop goes on (after a
  // pause, so a fault that repeats does not spin).
  void CaptureLoop(Camera& camera, const std::atomic<bool>& stop) {
    CameraFrame frame;
    std::uint64_t sequence = 0;
    while (!stop.load()) {
      try {
        if (camera.first) {
          frame = std::move(*camera.first);
          camera.first.reset();
        } else if (const GrabResult result =
                       camera.source->Grab(&frame, std::chrono::milliseconds(200));
                   result != GrabResult::kFrame) {
          // A timeout, or a loss or end that the camera's state reports. An
          // ended stream (a replay played out) answers at once: wait, never
          // spin on it, which would take the cores from the tracker.
          if (result == GrabResult::kEnded) std::this_thread::sleep_for(kEndedPause);
          continue;
        }
        {
          std::lock_guard lock(mutex);
          camera.failing = false;
        }
        ProcessFrame(camera, frame, &sequence);
      } catch (const std::exception& e) {
        {
          std::lock_guard lock(mutex);
          ++camera.grab_failures;
          camera.failing = true;
          camera.last_error = e.what();
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
  }

  // Extract, encode, queue for publishing.
  void ProcessFrame(Camera& camera, CameraFrame& frame, std::uint64_t* sequence) {
    cv::Mat mask;
    const Clock::time_point grabbed = Clock::now();
    // A monochrome camera (Mono8) is segmented as grey colour.
    if (frame.image.type() == CV_8UC1) cv::cvtColor(frame.image, frame.image, cv::COLOR_GRAY2BGR);
    if (frame.image.size() != camera.plate_size) {
      std::lock_guard lock(mutex);
      ++camera.extraction_failures;
      camera.last_error = SizeMismatch(camera, frame.image.size());
      return;
    }
    net::SilhouetteMessage message;
    if (frame.image.type() != CV_8UC3 || !camera.extractor->Extract(frame.image, &mask)) {
      std::lock_guard lock(mutex);
      ++camera.extraction_failures;
      return;
    }
    message.envelope.sender = config.host + "/" + camera.config.name;
    message.envelope.sequence = (*sequence)++;
    message.camera = camera.config.rig_index;
    message.camera_name = camera.config.name;
    message.stamp = frame.stamp;
    message.mask = mask;
    if (cv::mean(frame.image)[0] < 2.0) message.flags |= net::kFlagDark;
    if (config.preview_max_side > 0) {
      net::SetPreview(frame.image, config.preview_max_side, config.preview_quality, &message);
    }
    Outgoing outgoing{net::EncodeSilhouette(message, config.mask_encoding), camera.config.rig_index,
                      grabbed};
    std::lock_guard lock(mutex);
    if (queue.size() >= kMaxQueue) queue.pop_front();
    queue.push_back(std::move(outgoing));
    queued.notify_one();
  }

  std::string SizeMismatch(const Camera& camera, cv::Size frame) const {
    return config.source.string() + ": cameras[" + std::to_string(camera.index) +
           "].background: " + camera.config.background.string() + " is " +
           std::to_string(camera.plate_size.width) + "x" +
           std::to_string(camera.plate_size.height) + ", camera " + camera.config.name +
           " delivers " + std::to_string(frame.width) + "x" + std::to_string(frame.height);
  }

  // At start-up, every camera's first frame (when it delivers one within a
  // few seconds) must match its plate: a wrong plate is a config error
  // (exit 2), not something to discover frame by frame.
  void CheckFirstFrames() {
    // All cameras at once, so that a camera waiting for its trigger delays
    // the start by 5 s, not 5 s per camera.
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    std::vector<std::thread> waits;
    for (auto& camera : cameras) {
      waits.emplace_back([this, c = camera.get(), deadline] {
        CameraFrame frame;
        try {
          while (Clock::now() < deadline) {
            const GrabResult result = c->source->Grab(&frame, std::chrono::milliseconds(200));
            if (result == GrabResult::kFrame) {
              c->first = std::move(frame);
              return;
            }
            if (result == GrabResult::kEnded) return;
          }
        } catch (const std::exception& e) {
          std::lock_guard lock(mutex);
          ++c->grab_failures;
          c->failing = true;
          c->last_error = e.what();
        }
      });
    }
    for (std::thread& wait : waits) wait.join();
    for (auto& camera : cameras) {
      if (camera->first && camera->first->image.size() != camera->plate_size) {
        const std::string error = SizeMismatch(*camera, camera->first->image.size());
        for (auto& c : cameras) c->source->Stop();
        throw InputError(error);
      }
    }
  }

  Camera* ByRigIndex(int rig_index) {
    for (auto& camera : cameras) {
      if (camera->config.rig_index == rig_index) return camera.get();
    }
    return nullptr;
  }

  // Answers the control requests waiting now (a bounded number per turn, so
  // publishing never waits behind a flood).
  void AnswerControlRequests() {
    net::AnswerControlRequests(control, [this](const std::string& request) {
      return request == "status" ? self->StatusJson() : net::UnknownRequestReply(request);
    });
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
  impl_->self = this;
  impl_->config = config;
  if (!config.security.authorised_keys_folder.empty()) {
    impl_->authenticator = std::make_unique<net::CurveAuthenticator>(
        impl_->context, net::ReadAuthorisedKeys(config.security.authorised_keys_folder));
  }
  for (const AcquireCameraConfig& camera_config : config.cameras) {
    auto camera = std::make_unique<Impl::Camera>();
    camera->index = static_cast<int>(impl_->cameras.size());
    camera->config = camera_config;
    std::string why;
    const cv::Mat plate = ReadImageFile(camera_config.background, ImageColour::kBgr, &why);
    if (plate.empty()) {
      throw InputError(config.source.string() + ": cameras[" + std::to_string(camera->index) +
                       "].background: " + camera_config.background.string() +
                       " is missing or not an image (" + why + ")");
    }
    camera->plate_size = plate.size();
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
  impl_->control.set(zmq::sockopt::router_mandatory, 0);  // a vanished client's reply is dropped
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
  impl.CheckFirstFrames();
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
    impl.AnswerControlRequests();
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
    s.state = camera->failing ? CameraState::kDisconnected : camera->source->state();
    s.camera = camera->source->statistics();
    s.grab_failures = camera->grab_failures;
    // A loss the backend reports now wins over an older failure of ours.
    const bool backend_down = camera->source->state() != CameraState::kStreaming;
    s.last_error = camera->last_error.empty() || (backend_down && !s.camera.last_error.empty())
                       ? s.camera.last_error
                       : camera->last_error;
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
                       {"grab_failures", s.grab_failures},
                       {"latency_ms", s.latency_ms},
                       {"last_error", s.last_error},
                       {"stream_destination", s.camera.stream_destination}});
  }
  return nlohmann::json{{"host", impl_->config.host}, {"cameras", cameras}}.dump();
}

}  // namespace scanimate::acquisition
