#include "scanimate/acquisition/camera.h"

#include <time.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <mutex>

#include "backends.h"
#include "scanimate/acquisition/camera_backend.h"
#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/error.h"

namespace scanimate::acquisition {
namespace {

std::mutex registry_mutex;

std::map<std::string, CameraBackend>& Registry() {
  static std::map<std::string, CameraBackend> registry = [] {
    std::map<std::string, CameraBackend> table;
    auto add = [&](CameraBackend backend) { table[backend.scheme] = std::move(backend); };
    add({"aravis", internal::OpenAravisCamera, internal::DiscoverAravisCameras});
    add({"v4l2", internal::OpenV4l2Camera, internal::DiscoverV4l2Cameras});
    add({"libcamera", internal::OpenLibcameraCamera, internal::DiscoverLibcameraCameras});
    add({"replay", internal::OpenReplayCamera, nullptr});
    return table;
  }();
  return registry;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string Decode(const std::string& text, const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%') {
      const int high = i + 1 < text.size() ? HexValue(text[i + 1]) : -1;
      const int low = i + 2 < text.size() ? HexValue(text[i + 2]) : -1;
      if (high < 0 || low < 0) throw InputError(uri + ": malformed percent escape in the URI");
      out += static_cast<char>(high * 16 + low);
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

}  // namespace

std::string_view TriggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFreeRun:
      return "free_run";
    case TriggerMode::kHardware:
      return "hardware";
    case TriggerMode::kSoftware:
      return "software";
  }
  return "?";
}

std::string_view GrabResultName(GrabResult result) {
  switch (result) {
    case GrabResult::kFrame:
      return "frame";
    case GrabResult::kTimeout:
      return "timeout";
    case GrabResult::kEnded:
      return "ended";
    case GrabResult::kLost:
      return "lost";
  }
  return "?";
}

std::string_view CameraStateName(CameraState state) {
  switch (state) {
    case CameraState::kStopped:
      return "stopped";
    case CameraState::kStreaming:
      return "streaming";
    case CameraState::kDisconnected:
      return "disconnected";
    case CameraState::kReconnecting:
      return "reconnecting";
  }
  return "?";
}

bool CameraSettings::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (exposure_us && !(*exposure_us > 0)) return fail("exposure_us must be > 0");
  if (gain_db && !(*gain_db >= -60 && *gain_db <= 60)) return fail("gain_db must be in [-60, 60]");
  if (frame_rate && !(*frame_rate > 0 && *frame_rate <= 10000)) {
    return fail("frame_rate must be in (0, 10000]");
  }
  if (width && (*width <= 0 || *width > 16384)) return fail("width must be in 1..16384");
  if (height && (*height <= 0 || *height > 16384)) return fail("height must be in 1..16384");
  if (width.has_value() != height.has_value()) return fail("width and height go together");
  if (trigger == TriggerMode::kHardware && trigger_line.empty()) {
    return fail("trigger_line must name a line for the hardware trigger");
  }
  if (num_buffers < 2 || num_buffers > 64) return fail("num_buffers must be in 2..64");
  if (!(reconnect_initial_s > 0)) return fail("reconnect_initial_s must be > 0");
  if (!(reconnect_max_s >= reconnect_initial_s)) {
    return fail("reconnect_max_s must be >= reconnect_initial_s");
  }
  if (!(loss_timeout_s > 0)) return fail("loss_timeout_s must be > 0");
  return true;
}

std::string SettingsResult::Summary() const {
  std::string text = status == Status::kValid      ? "valid"
                     : status == Status::kAdjusted ? "adjusted"
                                                   : "invalid";
  for (std::size_t i = 0; i < messages.size(); ++i) text += (i == 0 ? ": " : "; ") + messages[i];
  return text;
}

void SettingsResult::Adjust(std::string message) {
  if (status == Status::kValid) status = Status::kAdjusted;
  messages.push_back(std::move(message));
}

void SettingsResult::Refuse(std::string message) {
  status = Status::kInvalid;
  messages.push_back(std::move(message));
}

SettingsResult ValidateSettings(const CameraSettings& settings) {
  SettingsResult result;
  std::string why;
  if (!settings.IsValid(&why)) result.Refuse(why);
  return result;
}

CameraSource::~CameraSource() = default;

std::string CameraUri::Get(const std::string& key, const std::string& fallback) const {
  const auto it = query.find(key);
  return it == query.end() ? fallback : it->second;
}

double CameraUri::GetDouble(const std::string& key, double fallback) const {
  const auto it = query.find(key);
  if (it == query.end()) return fallback;
  char* end = nullptr;
  const double value = std::strtod(it->second.c_str(), &end);
  if (it->second.empty() || *end != '\0') {
    throw InputError(text + ": query key '" + key + "' must be a number, not '" + it->second + "'");
  }
  return value;
}

int CameraUri::GetInt(const std::string& key, int fallback) const {
  const auto it = query.find(key);
  if (it == query.end()) return fallback;
  char* end = nullptr;
  const long value = std::strtol(it->second.c_str(), &end, 10);
  if (it->second.empty() || *end != '\0' || value < -1000000000L || value > 1000000000L) {
    throw InputError(text + ": query key '" + key + "' must be an integer, not '" + it->second +
                     "'");
  }
  return static_cast<int>(value);
}

CameraUri ParseCameraUri(const std::string& uri) {
  CameraUri parsed;
  parsed.text = uri;
  const auto separator = uri.find("://");
  if (separator == std::string::npos || separator == 0) {
    throw InputError(uri + ": not a camera URI (expected scheme://..., e.g. aravis://DEVICE-ID)");
  }
  parsed.scheme = uri.substr(0, separator);
  for (char c : parsed.scheme) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') {
      throw InputError(uri + ": malformed URI scheme '" + parsed.scheme + "'");
    }
  }
  std::string rest = uri.substr(separator + 3);
  const auto question = rest.find('?');
  std::string query;
  if (question != std::string::npos) {
    query = rest.substr(question + 1);
    rest = rest.substr(0, question);
  }
  parsed.target = Decode(rest, uri);
  std::size_t start = 0;
  while (start < query.size()) {
    std::size_t end = query.find('&', start);
    if (end == std::string::npos) end = query.size();
    const std::string pair = query.substr(start, end - start);
    start = end + 1;
    if (pair.empty()) continue;
    const auto equals = pair.find('=');
    if (equals == std::string::npos || equals == 0) {
      throw InputError(uri + ": malformed query item '" + pair + "' (expected key=value)");
    }
    const std::string key = Decode(pair.substr(0, equals), uri);
    if (parsed.query.count(key)) throw InputError(uri + ": query key '" + key + "' given twice");
    parsed.query[key] = Decode(pair.substr(equals + 1), uri);
  }
  return parsed;
}

void RegisterCameraBackend(CameraBackend backend) {
  std::lock_guard lock(registry_mutex);
  Registry()[backend.scheme] = std::move(backend);
}

std::vector<std::string> CameraBackendSchemes() {
  std::lock_guard lock(registry_mutex);
  std::vector<std::string> schemes;
  for (const auto& [scheme, backend] : Registry()) schemes.push_back(scheme);
  return schemes;
}

std::unique_ptr<CameraSource> OpenCamera(const std::string& uri, int camera_index) {
  const CameraUri parsed = ParseCameraUri(uri);
  CameraBackend backend;
  {
    std::lock_guard lock(registry_mutex);
    const auto it = Registry().find(parsed.scheme);
    if (it == Registry().end()) {
      std::string known;
      for (const auto& [scheme, entry] : Registry()) known += (known.empty() ? "" : ", ") + scheme;
      throw InputError(uri + ": unknown camera scheme '" + parsed.scheme + "' (known: " + known +
                       ")");
    }
    backend = it->second;
  }
  return backend.open(parsed, camera_index);
}

std::vector<std::string> DiscoverCameras() {
  std::vector<std::string> uris;
  for (const char* scheme : {"aravis", "v4l2", "libcamera"}) {
    CameraBackend backend;
    {
      std::lock_guard lock(registry_mutex);
      const auto it = Registry().find(scheme);
      if (it == Registry().end() || !it->second.discover) continue;
      backend = it->second;
    }
    for (auto& found : backend.discover()) uris.push_back(std::move(found));
  }
  return uris;
}

std::int64_t HostNowNs() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1000000000LL + now.tv_nsec;
}

void FpsMeter::Tick(std::chrono::steady_clock::time_point now) {
  times_.push_back(now);
  while (times_.size() > 30) times_.pop_front();
}

double FpsMeter::fps() const {
  if (times_.size() < 2) return 0;
  const double seconds = std::chrono::duration<double>(times_.back() - times_.front()).count();
  return seconds > 0 ? static_cast<double>(times_.size() - 1) / seconds : 0;
}

CameraState ReportingCameraSource::state() const {
  std::lock_guard lock(mutex_);
  return state_;
}

CameraStatistics ReportingCameraSource::statistics() const {
  std::lock_guard lock(mutex_);
  return statistics_;
}

CameraSettings ReportingCameraSource::applied() const {
  std::lock_guard lock(mutex_);
  return applied_;
}

void ReportingCameraSource::SetApplied(CameraSettings applied) {
  std::lock_guard lock(mutex_);
  applied_ = std::move(applied);
}

void ReportingCameraSource::SetState(CameraState state) {
  std::lock_guard lock(mutex_);
  state_ = state;
}

void ReportingCameraSource::ReportLoss(const std::string& message) {
  std::lock_guard lock(mutex_);
  ++statistics_.losses;
  statistics_.last_error = message;
  state_ = CameraState::kDisconnected;
}

void ReportingCameraSource::ReportFailure(const std::string& message) {
  std::lock_guard lock(mutex_);
  ++statistics_.losses;
  statistics_.last_error = message;
  state_ = CameraState::kStopped;
}

void ReportingCameraSource::ReportReconnected() {
  std::lock_guard lock(mutex_);
  ++statistics_.reconnects;
}

void ReportingCameraSource::ReportReconnectFailed(const std::string& message) {
  std::lock_guard lock(mutex_);
  statistics_.last_error = message;
  state_ = CameraState::kDisconnected;
}

void ReconnectBackoff::Lost(const CameraSettings& settings) {
  attempt_ = 0;
  next_attempt_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(settings.reconnect_initial_s));
}

void ReconnectBackoff::Failed(const CameraSettings& settings) {
  ++attempt_;
  const double delay =
      BackoffDelay(attempt_, settings.reconnect_initial_s, settings.reconnect_max_s);
  next_attempt_ = Clock::now() +
                  std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(delay));
}

}  // namespace scanimate::acquisition
