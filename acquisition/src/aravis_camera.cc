// aravis://DEVICE-ID: GigE Vision and USB3 Vision cameras through libaravis
// (C API over GObject). DEVICE-ID is what arv_get_device_id reports
// ("Aravis-Fake-TEST1", "Basler-21234567") or a GigE camera's IP address.
//
// A GigE Vision camera streams to an address of this host, which the
// backend chooses rather than Aravis: Aravis's discovery can report a
// camera on any interface that heard it answer (the fake camera on
// 127.0.0.1 answers on eth0 too), and its packet socket then filters for
// the wrong address. The destination is, in order: the URI's
// stream_address=IP or interface=NAME, else the address this host's routing
// uses to reach the camera. A camera on one of this host's own addresses
// (the fake camera) streams over loopback, which a packet socket bound to a
// NIC never sees: it gets the standard socket. Query keys:
//   aravis://ID?interface=eth1      stream to eth1's IPv4 address
//   aravis://ID?stream_address=IP   stream to IP (an address of this host)
#include <arpa/inet.h>
#include <arv.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "backends.h"
#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/error.h"

namespace scanimate::acquisition::internal {
namespace {

using Clock = std::chrono::steady_clock;

// Takes a GError: its message (and frees it), or "" when there was none.
std::string Take(GError*& error) {
  if (error == nullptr) return "";
  std::string message = error->message ? error->message : "unknown error";
  g_clear_error(&error);
  return message;
}

std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string GenicamName(ArvPixelFormat format) {
  switch (format) {
    case ARV_PIXEL_FORMAT_MONO_8:
      return "Mono8";
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      return "BayerBG8";
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      return "BayerRG8";
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      return "BayerGR8";
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      return "BayerGB8";
    case ARV_PIXEL_FORMAT_RGB_8_PACKED:
      return "RGB8";
    case ARV_PIXEL_FORMAT_BGR_8_PACKED:
      return "BGR8";
    default:
      break;
  }
  std::ostringstream out;
  out << "0x" << std::hex << static_cast<unsigned>(format);
  return out.str();
}

// Guards Aravis's process-wide device list between discovery and lookup.
std::mutex discovery_mutex;

// This host's IPv4 addresses with their interfaces.
struct HostAddress {
  std::string interface;
  in_addr address{};
  bool loopback = false;
};

std::vector<HostAddress> HostAddresses() {
  std::vector<HostAddress> found;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return found;
  for (const ifaddrs* entry = list; entry != nullptr; entry = entry->ifa_next) {
    if (entry->ifa_addr == nullptr || entry->ifa_addr->sa_family != AF_INET) continue;
    HostAddress host;
    host.interface = entry->ifa_name;
    host.address = reinterpret_cast<const sockaddr_in*>(entry->ifa_addr)->sin_addr;
    host.loopback = (entry->ifa_flags & IFF_LOOPBACK) != 0;
    found.push_back(host);
  }
  freeifaddrs(list);
  return found;
}

std::string Dotted(in_addr address) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &address, text, sizeof text);
  return text;
}

// The local address this host's routing sends from to reach `camera` (a
// connected UDP socket sends nothing).
bool RouteSource(in_addr camera, in_addr* source) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  sockaddr_in peer{};
  peer.sin_family = AF_INET;
  peer.sin_port = htons(3956);  // GVCP
  peer.sin_addr = camera;
  sockaddr_in local{};
  socklen_t length = sizeof local;
  const bool ok = connect(fd, reinterpret_cast<const sockaddr*>(&peer), sizeof peer) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&local), &length) == 0;
  close(fd);
  if (ok) *source = local.sin_addr;
  return ok;
}

// Where a GigE Vision camera streams, and how this host receives it.
struct StreamRoute {
  std::string camera_address;  // the camera's IPv4 address
  std::string interface;       // this host's interface: "lo", "eth1"
  std::string address;         // the stream's destination, an address of `interface`
  bool packet_socket = true;   // false: the camera is this host, the stream comes over lo
};

// The GigE Vision camera `target` names: its IPv4 address, or "" when it is
// not a GigE Vision camera Aravis can see (USB3 Vision, the Fake interface,
// or absent: arv_camera_new then says why).
std::string GigECameraAddress(const std::string& target) {
  in_addr parsed{};
  if (inet_pton(AF_INET, target.c_str(), &parsed) == 1) return target;
  std::lock_guard lock(discovery_mutex);
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    const char* id = arv_get_device_id(i);
    const char* protocol = arv_get_device_protocol(i);
    const char* address = arv_get_device_address(i);
    if (id == nullptr || target != id) continue;
    if (protocol == nullptr || std::string(protocol) != "GigEVision" || address == nullptr) {
      return "";
    }
    return address;
  }
  return "";
}

// The host address the URI's stream_address= or interface= key names, or
// nullptr when it names none. Throws InputError naming the URI and key.
const HostAddress* AddressByKey(const CameraUri& uri, const std::vector<HostAddress>& host) {
  const std::string wanted = uri.Get("stream_address");
  if (!wanted.empty()) {
    in_addr address{};
    if (inet_pton(AF_INET, wanted.c_str(), &address) != 1) {
      throw InputError(uri.text + ": query key 'stream_address' must be an IPv4 address, not '" +
                       wanted + "'");
    }
    for (const HostAddress& entry : host) {
      if (entry.address.s_addr == address.s_addr) return &entry;
    }
    throw InputError(uri.text + ": query key 'stream_address': " + wanted +
                     " is not an address of this host");
  }
  const std::string interface = uri.Get("interface");
  if (!interface.empty()) {
    for (const HostAddress& entry : host) {
      if (entry.interface == interface) return &entry;
    }
    throw InputError(uri.text + ": query key 'interface': this host has no interface '" +
                     interface + "' with an IPv4 address");
  }
  return nullptr;
}

// The route for a camera at `camera_address`: the URI's key, else this
// host's routing. Throws InputError as AddressByKey.
StreamRoute ResolveRoute(const CameraUri& uri, const std::string& camera_address) {
  StreamRoute route;
  route.camera_address = camera_address;
  in_addr camera{};
  inet_pton(AF_INET, camera_address.c_str(), &camera);
  const std::vector<HostAddress> host = HostAddresses();
  const HostAddress* chosen = AddressByKey(uri, host);
  in_addr source{};
  if (chosen == nullptr && RouteSource(camera, &source)) {
    for (const HostAddress& entry : host) {
      if (entry.address.s_addr == source.s_addr && chosen == nullptr) chosen = &entry;
    }
  }
  if (chosen == nullptr) return route;  // no route: Aravis chooses
  route.interface = chosen->interface;
  route.address = Dotted(chosen->address);
  // A camera on one of this host's addresses: the kernel delivers its
  // stream over loopback whatever the destination.
  for (const HostAddress& entry : host) {
    if (entry.address.s_addr == camera.s_addr) route.packet_socket = false;
  }
  if ((ntohl(camera.s_addr) >> 24) == 127) route.packet_socket = false;
  return route;
}

class AravisCamera final : public HardwareCameraSource {
 public:
  AravisCamera(const CameraUri& uri, int camera_index) : HardwareCameraSource(uri, camera_index) {
    for (const auto& [key, value] : uri.query) {
      if (key != "interface" && key != "stream_address") {
        throw InputError(uri.text + ": unknown query key '" + key +
                         "' (interface, stream_address)");
      }
    }
    if (uri.query.count("interface") && uri.query.count("stream_address")) {
      throw InputError(uri.text + ": give 'interface' or 'stream_address', not both");
    }
    AddressByKey(uri, HostAddresses());  // a bad key is the user's, not a missing camera
    std::string why;
    if (!OpenDevice(&why)) throw InputError(uri.text + ": no camera found (" + why + ")");
  }
  ~AravisCamera() override {
    Shutdown();
    for (std::thread& release : releases_) release.join();
  }

 private:
  static void OnControlLost(ArvDevice*, gpointer self) {
    static_cast<AravisCamera*>(self)->control_lost_.store(true);
  }

  bool device_open() const override { return camera_ != nullptr; }
  bool streaming() const override { return stream_ != nullptr; }

  bool OpenDevice(std::string* why) override {
    GError* error = nullptr;
    const std::string& target = camera_uri().target;
    // A GigE Vision camera is opened on the route chosen here; anything
    // else (USB3 Vision, the Fake interface) by Aravis's own lookup.
    const std::string address = target.empty() ? "" : GigECameraAddress(target);
    try {
      route_ = address.empty() ? StreamRoute{} : ResolveRoute(camera_uri(), address);
    } catch (const InputError& bad_key) {  // an interface gone since the camera was opened
      *why = bad_key.what();
      return false;
    }
    if (!route_.address.empty()) {
      GInetAddress* local = g_inet_address_new_from_string(route_.address.c_str());
      GInetAddress* remote = g_inet_address_new_from_string(route_.camera_address.c_str());
      ArvDevice* device = arv_gv_device_new(local, remote, &error);
      g_object_unref(local);
      g_object_unref(remote);
      if (device != nullptr) {
        arv_gv_device_set_stream_options(ARV_GV_DEVICE(device),
                                         route_.packet_socket
                                             ? ARV_GV_STREAM_OPTION_NONE
                                             : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
        camera_ = arv_camera_new_with_device(device, &error);
        g_object_unref(device);  // the camera holds its own reference
      }
    } else {
      camera_ = arv_camera_new(target.empty() ? nullptr : target.c_str(), &error);
    }
    if (camera_ == nullptr) {
      *why = Take(error);
      if (why->empty()) *why = "no such device";
      return false;
    }
    Take(error);
    control_lost_.store(false);
    device_ = arv_camera_get_device(camera_);
    g_signal_connect(device_, "control-lost", G_CALLBACK(&AravisCamera::OnControlLost), this);
    return true;
  }

  // `lost`: the camera is gone; its object is released on a background
  // thread, since libaravis then waits seconds for control-release and
  // heartbeat answers that will not come, and Grab must not.
  void CloseDevice(bool lost) override {
    if (lost) {
      resent_before_ += StreamResent();
    } else {
      StopStream();
    }
    if (device_ != nullptr) g_signal_handlers_disconnect_by_data(device_, this);
    device_ = nullptr;
    if (lost) {
      ArvStream* stream = stream_;
      ArvCamera* camera = camera_;
      stream_ = nullptr;
      camera_ = nullptr;
      releases_.emplace_back([stream, camera] {
        if (stream != nullptr) g_object_unref(stream);
        if (camera != nullptr) g_object_unref(camera);
      });
    } else {
      g_clear_object(&camera_);
    }
  }

  bool StartStream(std::string* why) override {
    GError* error = nullptr;
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    if (stream_ == nullptr) {
      *why = Take(error);
      return false;
    }
    if (ARV_IS_GV_STREAM(stream_)) {
      g_object_set(stream_, "packet-resend",
                   settings().packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                            : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                   nullptr);
    }
    const guint payload = arv_camera_get_payload(camera_, &error);
    if ((*why = Take(error)) != "") {
      g_clear_object(&stream_);
      return false;
    }
    if (ARV_IS_GV_STREAM(stream_)) {
      // Room for a few whole frames: a camera sends each frame as one burst,
      // and the default socket buffer (about 200 KB) overflows at one 512x512
      // frame as soon as the receiving thread is late (a loaded host).
      g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED,
                   "socket-buffer-size", static_cast<gint>(std::min<guint>(4 * payload, 64 << 20)),
                   nullptr);
    }
    for (int i = 0; i < settings().num_buffers; ++i) {
      arv_stream_push_buffer(stream_, arv_buffer_new(payload, nullptr));
    }
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    Take(error);  // some cameras have no AcquisitionMode: not fatal
    arv_camera_start_acquisition(camera_, &error);
    if ((*why = Take(error)) != "") {
      g_clear_object(&stream_);
      return false;
    }
    have_last_id_ = false;
    trigger_sent_ = false;
    std::lock_guard lock(mutex_);
    statistics_.stream_destination = StreamDestination();
    return true;
  }

  // "lo 127.0.0.1:40000 (socket)"; "" when not GigE Vision.
  std::string StreamDestination() const {
    if (stream_ == nullptr || !ARV_IS_GV_STREAM(stream_)) return "";
    const std::string port = std::to_string(arv_gv_stream_get_port(ARV_GV_STREAM(stream_)));
    if (route_.address.empty()) return "port " + port + " (chosen by Aravis)";
    return route_.interface + " " + route_.address + ":" + port +
           (route_.packet_socket ? " (packet socket)" : " (socket)");
  }

  void StopStream() override {
    if (stream_ == nullptr) return;
    resent_before_ += StreamResent();
    if (camera_ != nullptr && !control_lost_.load()) {
      GError* error = nullptr;
      arv_camera_stop_acquisition(camera_, &error);
      Take(error);
    }
    g_clear_object(&stream_);
  }

  // Resent packets of the current stream (GigE Vision only).
  std::int64_t StreamResent() const {
    if (stream_ == nullptr || !ARV_IS_GV_STREAM(stream_)) return 0;
    return static_cast<std::int64_t>(
        arv_stream_get_info_uint64_by_name(stream_, "n_resent_packets"));
  }

  bool BeforeWait(std::string* why) override {
    if (control_lost_.load()) {
      *why = "control lost (the camera stopped answering)";
      return false;
    }
    if (settings().trigger == TriggerMode::kSoftware && !trigger_sent_) {
      GError* error = nullptr;
      arv_camera_software_trigger(camera_, &error);
      const std::string message = Take(error);
      if (!message.empty()) {
        *why = "software trigger failed: " + message;
        return false;
      }
      trigger_sent_ = true;
    }
    return true;
  }

  Wait WaitForFrame(Clock::time_point until, CameraFrame* frame, std::string*) override {
    const auto left = std::max<std::int64_t>(
        0, std::chrono::duration_cast<std::chrono::microseconds>(until - Clock::now()).count());
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, static_cast<guint64>(left));
    if (buffer == nullptr) return Wait::kNothing;
    const bool delivered = Deliver(buffer, frame);
    arv_stream_push_buffer(stream_, buffer);
    if (!delivered) return Wait::kSkipped;
    trigger_sent_ = false;
    return Wait::kFrame;
  }

  bool Deliver(ArvBuffer* buffer, CameraFrame* frame) {
    const ArvBufferStatus status = arv_buffer_get_status(buffer);
    if (status != ARV_BUFFER_STATUS_SUCCESS) {
      std::lock_guard lock(mutex_);
      if (status == ARV_BUFFER_STATUS_MISSING_PACKETS || status == ARV_BUFFER_STATUS_TIMEOUT ||
          status == ARV_BUFFER_STATUS_SIZE_MISMATCH ||
          status == ARV_BUFFER_STATUS_WRONG_PACKET_ID) {
        ++statistics_.incomplete;
      } else {
        ++statistics_.dropped;
      }
      return false;
    }
    size_t size = 0;
    const void* data = arv_buffer_get_image_data(buffer, &size);
    const int width = arv_buffer_get_image_width(buffer);
    const int height = arv_buffer_get_image_height(buffer);
    const ArvPixelFormat pixel_format = arv_buffer_get_image_pixel_format(buffer);
    const std::string name = GenicamName(pixel_format);
    cv::Mat image;
    PixelFormat format = PixelFormat::kBgr8;
    const auto bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    if (data == nullptr || width <= 0 || height <= 0) {
      std::lock_guard lock(mutex_);
      ++statistics_.incomplete;
      return false;
    }
    auto* raw = static_cast<unsigned char*>(const_cast<void*>(data));
    if (name == "Mono8" && size >= bytes) {
      image = cv::Mat(height, width, CV_8UC1, raw).clone();
      format = PixelFormat::kMono8;
    } else if (const auto code = BayerToBgrCode(name); code && size >= bytes) {
      const cv::Mat mosaic(height, width, CV_8UC1, raw);
      if (!settings().debayer && name == "BayerBG8") {
        image = mosaic.clone();
        format = PixelFormat::kBayerBggr8;
      } else {
        cv::cvtColor(mosaic, image, *code);
      }
    } else if ((name == "RGB8" || name == "BGR8") && size >= 3 * bytes) {
      const cv::Mat packed(height, width, CV_8UC3, raw);
      if (name == "RGB8") {
        cv::cvtColor(packed, image, cv::COLOR_RGB2BGR);
      } else {
        image = packed.clone();
      }
    } else {
      std::lock_guard lock(mutex_);
      ++statistics_.dropped;
      statistics_.last_error = camera_uri().text + ": unsupported pixel format " + name;
      return false;
    }
    const std::uint64_t id = arv_buffer_get_frame_id(buffer);
    {
      std::lock_guard lock(mutex_);
      RecordFrameLocked(
          have_last_id_ && id > last_id_ + 1 ? static_cast<std::int64_t>(id - last_id_ - 1) : 0);
      statistics_.resent_packets = resent_before_ + StreamResent();
    }
    // Frame indices keep increasing across reconnections (the camera's
    // counter restarts) and 16-bit GigE Vision wrap-arounds.
    if (!have_last_id_ || id <= last_id_) index_base_ = next_index_ - static_cast<std::int64_t>(id);
    have_last_id_ = true;
    last_id_ = id;
    frame->camera = camera_index();
    frame->stamp.frame_index = index_base_ + static_cast<std::int64_t>(id);
    next_index_ = frame->stamp.frame_index + 1;
    frame->stamp.device_timestamp_ns = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
    const auto system = static_cast<std::int64_t>(arv_buffer_get_system_timestamp(buffer));
    frame->stamp.host_timestamp_ns = system > 0 ? system : HostNowNs();
    frame->format = format;
    frame->image = std::move(image);
    return true;
  }

  // Applies settings() to the open camera, recording what was adjusted.
  void ApplySettings(SettingsResult* result) override {
    const CameraSettings& wanted = settings();
    GError* error = nullptr;
    CameraSettings applied = wanted;
    if (!wanted.pixel_format.empty()) {
      guint n = 0;
      const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, &error);
      Take(error);
      bool offered = false;
      std::string list;
      for (guint i = 0; formats != nullptr && i < n; ++i) {
        offered = offered || wanted.pixel_format == formats[i];
        list += std::string(i ? ", " : "") + formats[i];
      }
      g_free(formats);
      if (!offered) {
        result->Refuse("pixel format " + wanted.pixel_format + " is not offered (" + list + ")");
      } else {
        arv_camera_set_pixel_format_from_string(camera_, wanted.pixel_format.c_str(), &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse("pixel format " + wanted.pixel_format + ": " + message);
        }
      }
    }
    const std::string current = GenicamName(arv_camera_get_pixel_format(camera_, &error));
    Take(error);
    if (!wanted.debayer && BayerToBgrCode(current) && current != "BayerBG8") {
      result->Adjust("raw " + current +
                     " is delivered debayered: only the BGGR mosaic (BayerBG8) is kept raw");
    }
    applied.pixel_format = current;

    auto set_float = [&](const char* what, const std::optional<double>& value,
                         gboolean (*available)(ArvCamera*, GError**),
                         void (*bounds)(ArvCamera*, double*, double*, GError**),
                         void (*set)(ArvCamera*, double, GError**),
                         double (*get)(ArvCamera*, GError**), std::optional<double>* read_back) {
      const bool has = available(camera_, &error);
      Take(error);
      if (!has) {
        if (value) result->Refuse(std::string(what) + ": the camera has no such feature");
        read_back->reset();
        return;
      }
      if (value) {
        double low = 0, high = 0;
        bounds(camera_, &low, &high, &error);
        Take(error);
        double wanted = *value;
        if (high > low && (wanted < low || wanted > high)) {
          wanted = std::clamp(wanted, low, high);
          result->Adjust(std::string(what) + " " + Number(*value) + " is outside [" + Number(low) +
                         ", " + Number(high) + "]; using " + Number(wanted));
        }
        set(camera_, wanted, &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse(std::string(what) + ": " + message);
        }
      }
      const double actual = get(camera_, &error);
      if (Take(error).empty()) {
        if (value && std::abs(actual - *value) > 0.01 * std::abs(*value) + 1e-9 &&
            result->status == SettingsResult::Status::kValid) {
          result->Adjust(std::string(what) + " " + Number(*value) + " became " + Number(actual));
        }
        *read_back = actual;
      }
    };
    set_float("exposure_us", wanted.exposure_us, arv_camera_is_exposure_time_available,
              arv_camera_get_exposure_time_bounds, arv_camera_set_exposure_time,
              arv_camera_get_exposure_time, &applied.exposure_us);
    set_float("gain_db", wanted.gain_db, arv_camera_is_gain_available, arv_camera_get_gain_bounds,
              arv_camera_set_gain, arv_camera_get_gain, &applied.gain_db);
    set_float("frame_rate", wanted.frame_rate, arv_camera_is_frame_rate_available,
              arv_camera_get_frame_rate_bounds, arv_camera_set_frame_rate,
              arv_camera_get_frame_rate, &applied.frame_rate);

    switch (wanted.trigger) {
      case TriggerMode::kFreeRun:
        arv_camera_clear_triggers(camera_, &error);
        Take(error);  // a camera without triggers runs free anyway
        break;
      case TriggerMode::kHardware: {
        guint n = 0;
        const char** sources = arv_camera_dup_available_trigger_sources(camera_, &n, &error);
        Take(error);
        bool offered = false;
        for (guint i = 0; sources != nullptr && i < n; ++i) {
          offered = offered || wanted.trigger_line == sources[i];
        }
        g_free(sources);
        if (!offered) {
          result->Refuse("trigger line " + wanted.trigger_line + " is not a trigger source");
          break;
        }
        arv_camera_set_trigger(camera_, wanted.trigger_line.c_str(), &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse("hardware trigger: " + message);
        }
        break;
      }
      case TriggerMode::kSoftware: {
        const bool supported = arv_camera_is_software_trigger_supported(camera_, &error);
        Take(error);
        if (!supported) {
          result->Refuse("the camera has no software trigger");
          break;
        }
        arv_camera_set_trigger(camera_, "Software", &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse("software trigger: " + message);
        }
        break;
      }
    }

    if (wanted.ptp) {
      bool done = false;
      for (const char* feature : {"PtpEnable", "GevIEEE1588"}) {
        const bool has = arv_camera_is_feature_available(camera_, feature, &error);
        Take(error);
        if (!has) continue;
        arv_camera_set_boolean(camera_, feature, TRUE, &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse(std::string("ptp: ") + feature + ": " + message);
        }
        done = true;
        break;
      }
      if (!done) {
        result->Adjust(
            "ptp: the camera has no PtpEnable or GevIEEE1588 feature; its timestamps are its own "
            "free-running clock");
        applied.ptp = false;
      }
    }
    std::lock_guard lock(mutex_);
    applied_ = applied;
  }

  ArvCamera* camera_ = nullptr;
  ArvDevice* device_ = nullptr;  // owned by camera_
  ArvStream* stream_ = nullptr;
  StreamRoute route_;  // of a GigE Vision camera; empty otherwise
  std::atomic<bool> control_lost_{false};
  bool trigger_sent_ = false;
  bool have_last_id_ = false;
  std::uint64_t last_id_ = 0;
  std::int64_t index_base_ = 0;
  std::int64_t next_index_ = 0;
  std::int64_t resent_before_ = 0;     // resent packets of earlier streams
  std::vector<std::thread> releases_;  // releasing lost cameras; joined at destruction
};

}  // namespace

std::unique_ptr<CameraSource> OpenAravisCamera(const CameraUri& uri, int camera_index) {
  // Aravis's in-process fake interface ("Fake_1") is off unless asked for.
  if (uri.target.rfind("Fake_", 0) == 0) arv_enable_interface("Fake");
  return std::make_unique<AravisCamera>(uri, camera_index);
}

std::vector<std::string> DiscoverAravisCameras() {
  std::lock_guard lock(discovery_mutex);
  arv_update_device_list();
  std::vector<std::string> uris;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    if (const char* id = arv_get_device_id(i)) uris.push_back(std::string("aravis://") + id);
  }
  return uris;
}

}  // namespace scanimate::acquisition::internal
