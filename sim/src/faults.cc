#include "scanimate/sim/faults.h"

#include <cassert>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string_view>
#include <type_traits>

#include "scanimate/core/error.h"

namespace scanimate::sim {
namespace {

// splitmix64: a well-mixed hash, so each (seed, camera, frame, purpose) has
// its own independent uniform number without any sequential state.
std::uint64_t Mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

enum Purpose : std::uint64_t { kDrop = 1, kJitter = 2, kFlickerPhase = 3, kOffset = 4, kDrift = 5 };

double Uniform(std::uint32_t seed, std::int64_t camera, std::int64_t frame, Purpose purpose) {
  std::uint64_t h = Mix(seed);
  h = Mix(h ^ static_cast<std::uint64_t>(camera));
  h = Mix(h ^ static_cast<std::uint64_t>(frame));
  h = Mix(h ^ purpose);
  return static_cast<double>(h >> 11) * 0x1.0p-53;  // [0, 1)
}

bool InRange(std::int64_t k, std::int64_t from, std::int64_t until) {
  return from >= 0 && k >= from && (until < 0 || k < until);
}

std::int64_t Nanoseconds(double seconds) { return std::llround(seconds * 1e9); }

}  // namespace

bool FaultOptions::IsValid(std::string* why) const {
  auto fail = [why](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    const CameraFaults& f = cameras[c];
    const std::string camera = "faults: camera " + std::to_string(c) + ": ";
    if (!(f.drop_probability >= 0 && f.drop_probability <= 1))
      return fail(camera + "drop_probability must be in [0, 1]");
    if (!std::isfinite(f.clock_offset_s)) return fail(camera + "clock_offset_s must be finite");
    if (!(std::abs(f.clock_drift_ppm) < 10000))
      return fail(camera + "clock_drift_ppm must be within +-10000");
    if (f.dark_until_frame >= 0 && f.dark_until_frame < f.dark_from_frame) {
      return fail(camera + "dark_until_frame is before dark_from_frame");
    }
    if (f.reconnect_at_frame >= 0 && f.reconnect_at_frame < f.disconnect_from_frame) {
      return fail(camera + "reconnect_at_frame is before disconnect_from_frame");
    }
  }
  if (!(timestamp_jitter_s >= 0 && timestamp_jitter_s < 1))
    return fail("faults: timestamp_jitter_s must be in [0, 1)");
  if (!(transfer_latency_s >= 0 && transfer_latency_s < 1))
    return fail("faults: transfer_latency_s must be in [0, 1)");
  if (!(lighting_change_gain > 0 && lighting_change_gain < 10))
    return fail("faults: lighting_change_gain must be in (0, 10)");
  if (!(flicker_amplitude >= 0 && flicker_amplitude < 0.9))
    return fail("faults: flicker_amplitude must be in [0, 0.9)");
  if (!(flicker_hz >= 0 && flicker_hz < 1000))
    return fail("faults: flicker_hz must be in [0, 1000)");
  return true;
}

FaultOptions FaultOptions::RandomClocks(int num_cameras, double max_offset_s, double max_drift_ppm,
                                        std::uint32_t seed) {
  FaultOptions options;
  options.seed = seed;
  options.cameras.resize(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    options.cameras[c].clock_offset_s = max_offset_s * (2 * Uniform(seed, c, -1, kOffset) - 1);
    options.cameras[c].clock_drift_ppm = max_drift_ppm * (2 * Uniform(seed, c, -1, kDrift) - 1);
  }
  return options;
}

FaultModel::FaultModel(const FaultOptions& options, int num_cameras, double fps)
    : options_(options), per_camera_(options.cameras), fps_(fps) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  if (!(fps > 0)) throw std::invalid_argument("faults: fps must be positive");
  per_camera_.resize(std::max<std::size_t>(per_camera_.size(), num_cameras));
}

CameraFrameFate FaultModel::Fate(int camera, std::int64_t k) const {
  const CameraFaults& f = per_camera_.at(camera);
  CameraFrameFate fate;
  const std::uint32_t seed = options_.seed;
  if (InRange(k, f.disconnect_from_frame, f.reconnect_at_frame) ||
      Uniform(seed, camera, k, kDrop) < f.drop_probability) {
    fate.delivered = false;
    return fate;
  }
  fate.dark = InRange(k, f.dark_from_frame, f.dark_until_frame);
  const double t = FrameTime(k);
  fate.stamp.frame_index = k;
  fate.stamp.device_timestamp_ns =
      Nanoseconds(t * (1 + f.clock_drift_ppm * 1e-6) + f.clock_offset_s);
  const double jitter = options_.timestamp_jitter_s * (2 * Uniform(seed, camera, k, kJitter) - 1);
  fate.stamp.host_timestamp_ns = Nanoseconds(t + options_.transfer_latency_s + jitter);
  double gain = 1.0;
  if (options_.lighting_change_frame >= 0 && k >= options_.lighting_change_frame)
    gain *= options_.lighting_change_gain;
  if (options_.flicker_amplitude > 0) {
    const double phase = 2 * std::numbers::pi * Uniform(seed, camera, -1, kFlickerPhase);
    gain *= 1 + options_.flicker_amplitude *
                    std::sin(2 * std::numbers::pi * options_.flicker_hz * t + phase);
  }
  fate.light_gain = gain;
  return fate;
}

}  // namespace scanimate::sim

namespace scanimate::sim {
namespace {

// "CAM:FROM[:UNTIL]" -> camera and frame range; UNTIL -1 means to the end.
struct CameraRange {
  int camera;
  std::int64_t from;
  std::int64_t until;
};

template <typename T>
T ParseNumber(std::string_view text, const std::string& option) {
  T value{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) {
    throw InputError(option + ": '" + std::string(text) + "' is not a number");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) {
      throw InputError(option + ": '" + std::string(text) + "' is not a finite number");
    }
  }
  return value;
}

CameraRange ParseCameraRange(const std::string& text, const std::string& option, int num_cameras) {
  std::vector<std::string_view> parts;
  std::string_view rest = text;
  while (true) {
    const std::size_t colon = rest.find(':');
    parts.push_back(rest.substr(0, colon));
    if (colon == std::string_view::npos) break;
    rest.remove_prefix(colon + 1);
  }
  if (parts.size() < 2 || parts.size() > 3)
    throw InputError(option + ": expected CAM:FROM[:UNTIL], got '" + text + "'");
  CameraRange range{ParseNumber<int>(parts[0], option), ParseNumber<std::int64_t>(parts[1], option),
                    parts.size() == 3 ? ParseNumber<std::int64_t>(parts[2], option) : -1};
  if (range.camera < 0 || range.camera >= num_cameras) {
    throw InputError(option + ": camera " + std::to_string(range.camera) + " is not in 0.." +
                     std::to_string(num_cameras - 1));
  }
  if (range.from < 0 || (range.until >= 0 && range.until <= range.from)) {
    throw InputError(option + ": the frame range of '" + text + "' is empty or negative");
  }
  return range;
}

}  // namespace

FaultOptions MakeFaultOptions(const FaultSpec& spec, int num_cameras, std::uint32_t seed) {
  assert(num_cameras > 0);
  FaultOptions faults =
      FaultOptions::RandomClocks(num_cameras, spec.clock_offset_s, spec.clock_drift_ppm, seed);
  for (CameraFaults& camera : faults.cameras) camera.drop_probability = spec.drop_rate;
  faults.timestamp_jitter_s = spec.jitter_ms * 1e-3;
  faults.flicker_amplitude = spec.flicker;
  for (const std::string& text : spec.dark) {
    const CameraRange range = ParseCameraRange(text, "--dark", num_cameras);
    faults.cameras[range.camera].dark_from_frame = range.from;
    faults.cameras[range.camera].dark_until_frame = range.until;
  }
  for (const std::string& text : spec.disconnect) {
    const CameraRange range = ParseCameraRange(text, "--disconnect", num_cameras);
    faults.cameras[range.camera].disconnect_from_frame = range.from;
    faults.cameras[range.camera].reconnect_at_frame = range.until;
  }
  if (!spec.lighting_change.empty()) {
    const std::string_view text = spec.lighting_change;
    const std::size_t colon = text.find(':');
    if (colon == std::string::npos) throw InputError("--lighting-change: expected FRAME:GAIN");
    faults.lighting_change_frame =
        ParseNumber<std::int64_t>(text.substr(0, colon), "--lighting-change");
    faults.lighting_change_gain = ParseNumber<double>(text.substr(colon + 1), "--lighting-change");
  }
  std::string why;
  if (!faults.IsValid(&why)) throw InputError(why);
  return faults;
}

}  // namespace scanimate::sim
