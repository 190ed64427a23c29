#pragma once
// What goes wrong in a real studio, as settings of the simulated rig: the
// timing of every camera frame (clocks, jitter, drops) and what it shows
// (dark camera, lighting). Deterministic from a seed: the same settings give
// the same session.
//
// Timing model. Camera c exposes rig frame k at true time t_k = k / fps.
//  - device timestamp: the camera's own clock, which runs at (1 + drift_c)
//    and is offset_c ahead of true time (PTP off, free-running clocks);
//  - host timestamp: the capture host's clock at arrival, t_k plus a
//    transfer latency plus jitter (uniform within +-timestamp_jitter_s).
// Both are in nanoseconds since the session's start on their clock.
#include <cstdint>
#include <string>
#include <vector>

#include "scanimate/core/session.h"

namespace scanimate::sim {

struct CameraFaults {
  double drop_probability = 0.0;  // chance each frame is lost (not delivered)
  double clock_offset_s = 0.0;    // the device clock is ahead of true time by this
  double clock_drift_ppm = 0.0;   // the device clock runs fast by this (parts per million)
  // Frames [dark_from_frame, dark_until_frame) are black (lens cap, dead
  // sensor): delivered with timestamps, but no picture. -1: never.
  std::int64_t dark_from_frame = -1;
  std::int64_t dark_until_frame = -1;  // -1: to the end
  // Frames [disconnect_from_frame, reconnect_at_frame) never arrive (cable
  // pulled). -1: never / not again.
  std::int64_t disconnect_from_frame = -1;
  std::int64_t reconnect_at_frame = -1;
};

struct FaultOptions {
  // Per camera; cameras beyond the list have no camera-specific fault.
  std::vector<CameraFaults> cameras;
  double timestamp_jitter_s = 0.0;    // host timestamps jitter uniformly within +-this
  double transfer_latency_s = 0.004;  // mean delay from exposure to arrival at the host
  // From this frame on the studio light changes by lighting_change_gain
  // (a door opens, a lamp fails). -1: never.
  std::int64_t lighting_change_frame = -1;
  double lighting_change_gain = 0.6;
  // Exposure flicker (mains lighting beating with the exposure): every
  // camera's gain varies by up to +-flicker_amplitude, each with its phase.
  double flicker_amplitude = 0.0;
  double flicker_hz = 1.3;  // beat frequency seen in the frames
  std::uint32_t seed = 1;

  bool IsValid(std::string* why) const;
  // Same faults for every camera of an n-camera rig, with offsets and drifts
  // drawn uniformly within +-max_offset_s and +-max_drift_ppm from `seed`.
  static FaultOptions RandomClocks(int num_cameras, double max_offset_s, double max_drift_ppm,
                                   std::uint32_t seed);
};

// Faults as a user types them (`scanimate sim --drop-rate ... --dark 2:10:20`).
struct FaultSpec {
  double drop_rate = 0.0;        // every camera's drop_probability
  double jitter_ms = 0.0;        // timestamp jitter, +- ms
  double clock_offset_s = 0.0;   // camera clock offsets drawn within +- this
  double clock_drift_ppm = 0.0;  // camera clock drifts drawn within +- this
  // "CAM:FROM[:UNTIL]" each (UNTIL left out: to the end).
  std::vector<std::string> dark;        // the camera's frames are black
  std::vector<std::string> disconnect;  // the camera delivers nothing
  std::string lighting_change;          // "FRAME:GAIN"; empty: none
  double flicker = 0.0;                 // exposure flicker amplitude
};

// The fault settings of an n-camera rig from `spec` (clocks drawn from
// `seed`). Throws InputError naming the option (--dark, --disconnect,
// --lighting-change, ...) and the text at fault, or FaultOptions::IsValid's
// reason.
FaultOptions MakeFaultOptions(const FaultSpec& spec, int num_cameras, std::uint32_t seed);

// What one camera delivers for one rig frame.
struct CameraFrameFate {
  bool delivered = true;    // false: dropped or disconnected, nothing written
  bool dark = false;        // delivered black
  FrameStamp stamp;         // valid when delivered
  double light_gain = 1.0;  // exposure/lighting factor the renderer applies
};

class FaultModel {
 public:
  FaultModel(const FaultOptions& options, int num_cameras, double fps);

  CameraFrameFate Fate(int camera, std::int64_t frame_index) const;
  // True time of a rig frame, seconds since the start.
  double FrameTime(std::int64_t frame_index) const {
    return static_cast<double>(frame_index) / fps_;
  }
  const FaultOptions& options() const { return options_; }
  const CameraFaults& camera(int c) const { return per_camera_[c]; }

 private:
  FaultOptions options_;
  std::vector<CameraFaults> per_camera_;
  double fps_;
};

}  // namespace scanimate::sim
