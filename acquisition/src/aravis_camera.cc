// aravis://DEVICE-ID: GigE Vision and USB3 Vision cameras through libaravis
// (C API over GObject). DEVICE-ID is what arv_get_device_id reports
// ("Aravis-Fake-TEST1", "Basler-21234567") or a GigE camera's IP address.
#include <arv.h>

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

class AravisCamera final : public ReportingCameraSource {
 public:
  AravisCamera(CameraUri uri, int camera_index) : uri_(std::move(uri)), index_(camera_index) {
    std::string why;
    if (!OpenDevice(&why)) throw InputError(uri_.text + ": no camera found (" + why + ")");
  }
  ~AravisCamera() override {
    CloseDevice();
    for (std::thread& release : releases_) release.join();
  }

  std::string uri() const override { return uri_.text; }

  SettingsResult Configure(const CameraSettings& settings) override {
    SettingsResult result;
    std::string why;
    if (!settings.IsValid(&why)) {
      result.Refuse(why);
      return result;
    }
    settings_ = settings;
    if (camera_ == nullptr) {
      result.Adjust("camera is disconnected; the settings apply when it reconnects");
      return result;
    }
    ApplySettings(&result);
    return result;
  }

  CameraSettings applied() const override {
    std::lock_guard lock(mutex_);
    return applied_;
  }

  void Start() override {
    started_ = true;
    if (camera_ == nullptr) return;  // reconnects on Grab
    std::string why;
    if (!StartStream(&why)) Lose("start failed: " + why);
  }

  void Stop() override {
    started_ = false;
    StopStream();
    SetState(CameraState::kStopped);
  }

  bool Grab(CameraFrame* frame, std::chrono::milliseconds timeout) override {
    const auto deadline = Clock::now() + timeout;
    if (!started_) return false;
    while (true) {
      if (stream_ == nullptr) {
        if (Clock::now() >= backoff_.next_attempt()) {
          TryReconnect();
          if (stream_ == nullptr) {
            const auto now = Clock::now();
            if (now >= deadline) return false;
            std::this_thread::sleep_until(std::min(deadline, backoff_.next_attempt()));
            if (Clock::now() >= deadline) return false;
            continue;
          }
        } else {
          std::this_thread::sleep_until(std::min(deadline, backoff_.next_attempt()));
          if (Clock::now() >= deadline) return false;
          continue;
        }
      }
      if (control_lost_.load()) {
        Lose("control lost (the camera stopped answering)");
        continue;
      }
      if (settings_.trigger == TriggerMode::kSoftware && !trigger_sent_) {
        GError* error = nullptr;
        arv_camera_software_trigger(camera_, &error);
        const std::string message = Take(error);
        if (!message.empty()) {
          Lose("software trigger failed: " + message);
          continue;
        }
        trigger_sent_ = true;
      }
      const auto now = Clock::now();
      const auto remaining = std::max<std::int64_t>(
          0, std::chrono::duration_cast<std::chrono::microseconds>(deadline - now).count());
      // Pop in short slices so a loss is noticed within the timeout.
      const std::int64_t slice = std::min<std::int64_t>(remaining, 200000);
      ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, static_cast<guint64>(slice));
      if (buffer == nullptr) {
        const double silent = std::chrono::duration<double>(Clock::now() - last_frame_).count();
        if (silent > settings_.loss_timeout_s) {
          Lose("no frame for " + Number(std::round(silent * 10) / 10) + " s");
          continue;
        }
        if (Clock::now() >= deadline) return false;
        continue;
      }
      const bool delivered = Deliver(buffer, frame);
      arv_stream_push_buffer(stream_, buffer);
      if (delivered) {
        trigger_sent_ = false;
        return true;
      }
      if (Clock::now() >= deadline) return false;
    }
  }

 private:
  static void OnControlLost(ArvDevice*, gpointer self) {
    static_cast<AravisCamera*>(self)->control_lost_.store(true);
  }

  bool OpenDevice(std::string* why) {
    GError* error = nullptr;
    camera_ = arv_camera_new(uri_.target.empty() ? nullptr : uri_.target.c_str(), &error);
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
  void CloseDevice(bool lost = false) {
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

  bool StartStream(std::string* why) {
    GError* error = nullptr;
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    if (stream_ == nullptr) {
      *why = Take(error);
      return false;
    }
    if (ARV_IS_GV_STREAM(stream_)) {
      g_object_set(stream_, "packet-resend",
                   settings_.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                           : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                   nullptr);
    }
    const guint payload = arv_camera_get_payload(camera_, &error);
    if ((*why = Take(error)) != "") return false;
    for (int i = 0; i < settings_.num_buffers; ++i) {
      arv_stream_push_buffer(stream_, arv_buffer_new(payload, nullptr));
    }
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    Take(error);  // some cameras have no AcquisitionMode: not fatal
    arv_camera_start_acquisition(camera_, &error);
    if ((*why = Take(error)) != "") {
      g_clear_object(&stream_);
      return false;
    }
    last_frame_ = Clock::now();
    have_last_id_ = false;
    trigger_sent_ = false;
    fps_.Reset();
    SetState(CameraState::kStreaming);
    return true;
  }

  // `lost`: the camera is gone, so do not wait for it to answer.
  void StopStream(bool lost = false) {
    if (stream_ == nullptr) return;
    resent_before_ += StreamResent();
    if (camera_ != nullptr && !lost && !control_lost_.load()) {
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

  void Lose(const std::string& reason) {
    ReportLoss(uri_.text + ": " + reason);
    CloseDevice(/*lost=*/true);
    backoff_.Lost(settings_);
  }

  void TryReconnect() {
    SetState(CameraState::kReconnecting);
    std::string why;
    if (OpenDevice(&why)) {
      SettingsResult ignored;
      ApplySettings(&ignored);
      if (StartStream(&why)) {
        ReportReconnected();
        return;
      }
      CloseDevice();
    }
    ReportReconnectFailed(uri_.text + ": reconnect failed: " + why);
    backoff_.Failed(settings_);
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
      if (!settings_.debayer && name == "BayerBG8") {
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
      statistics_.last_error = uri_.text + ": unsupported pixel format " + name;
      return false;
    }
    const std::uint64_t id = arv_buffer_get_frame_id(buffer);
    {
      std::lock_guard lock(mutex_);
      if (have_last_id_ && id > last_id_ + 1)
        statistics_.dropped += static_cast<std::int64_t>(id - last_id_ - 1);
      ++statistics_.frames;
      statistics_.resent_packets = resent_before_ + StreamResent();
      fps_.Tick(Clock::now());
      statistics_.fps = fps_.fps();
    }
    // Frame indices keep increasing across reconnections (the camera's
    // counter restarts) and 16-bit GigE Vision wrap-arounds.
    if (!have_last_id_) {
      index_base_ = next_index_ - static_cast<std::int64_t>(id);
    } else if (id <= last_id_) {
      index_base_ = next_index_ - static_cast<std::int64_t>(id);
    }
    have_last_id_ = true;
    last_id_ = id;
    last_frame_ = Clock::now();
    frame->camera = index_;
    frame->stamp.frame_index = index_base_ + static_cast<std::int64_t>(id);
    next_index_ = frame->stamp.frame_index + 1;
    frame->stamp.device_timestamp_ns = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
    const auto system = static_cast<std::int64_t>(arv_buffer_get_system_timestamp(buffer));
    frame->stamp.host_timestamp_ns = system > 0 ? system : HostNowNs();
    frame->format = format;
    frame->image = std::move(image);
    return true;
  }

  // Applies settings_ to the open camera, recording what was adjusted.
  void ApplySettings(SettingsResult* result) {
    GError* error = nullptr;
    CameraSettings applied = settings_;
    if (!settings_.pixel_format.empty()) {
      guint n = 0;
      const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, &error);
      Take(error);
      bool offered = false;
      std::string list;
      for (guint i = 0; formats != nullptr && i < n; ++i) {
        offered = offered || settings_.pixel_format == formats[i];
        list += std::string(i ? ", " : "") + formats[i];
      }
      g_free(formats);
      if (!offered) {
        result->Refuse("pixel format " + settings_.pixel_format + " is not offered (" + list + ")");
      } else {
        arv_camera_set_pixel_format_from_string(camera_, settings_.pixel_format.c_str(), &error);
        if (auto message = Take(error); !message.empty()) {
          result->Refuse("pixel format " + settings_.pixel_format + ": " + message);
        }
      }
    }
    const std::string current = GenicamName(arv_camera_get_pixel_format(camera_, &error));
    Take(error);
    if (!settings_.debayer && BayerToBgrCode(current) && current != "BayerBG8") {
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
    set_float("exposure_us", settings_.exposure_us, arv_camera_is_exposure_time_available,
              arv_camera_get_exposure_time_bounds, arv_camera_set_exposure_time,
              arv_camera_get_exposure_time, &applied.exposure_us);
    set_float("gain_db", settings_.gain_db, arv_camera_is_gain_available,
              arv_camera_get_gain_bounds, arv_camera_set_gain, arv_camera_get_gain,
              &applied.gain_db);
    set_float("frame_rate", settings_.frame_rate, arv_camera_is_frame_rate_available,
              arv_camera_get_frame_rate_bounds, arv_camera_set_frame_rate,
              arv_camera_get_frame_rate, &applied.frame_rate);

    switch (settings_.trigger) {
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
          offered = offered || settings_.trigger_line == sources[i];
        }
        g_free(sources);
        if (!offered) {
          result->Refuse("trigger line " + settings_.trigger_line + " is not a trigger source");
          break;
        }
        arv_camera_set_trigger(camera_, settings_.trigger_line.c_str(), &error);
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

    if (settings_.ptp) {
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

  const CameraUri uri_;
  const int index_;
  CameraSettings settings_;
  ArvCamera* camera_ = nullptr;
  ArvDevice* device_ = nullptr;  // owned by camera_
  ArvStream* stream_ = nullptr;
  std::atomic<bool> control_lost_{false};
  bool started_ = false;
  bool trigger_sent_ = false;
  bool have_last_id_ = false;
  std::uint64_t last_id_ = 0;
  std::int64_t index_base_ = 0;
  std::int64_t next_index_ = 0;
  std::int64_t resent_before_ = 0;  // resent packets of earlier streams
  Clock::time_point last_frame_;
  internal::ReconnectBackoff backoff_;
  FpsMeter fps_;
  std::vector<std::thread> releases_;  // releasing lost cameras; joined at destruction

  CameraSettings applied_;
};

}  // namespace

std::unique_ptr<CameraSource> OpenAravisCamera(const CameraUri& uri, int camera_index) {
  // Aravis's in-process fake interface ("Fake_1") is off unless asked for.
  if (uri.target.rfind("Fake_", 0) == 0) arv_enable_interface("Fake");
  return std::make_unique<AravisCamera>(uri, camera_index);
}

std::vector<std::string> DiscoverAravisCameras() {
  arv_update_device_list();
  std::vector<std::string> uris;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    if (const char* id = arv_get_device_id(i)) uris.push_back(std::string("aravis://") + id);
  }
  return uris;
}

}  // namespace scanimate::acquisition::internal
