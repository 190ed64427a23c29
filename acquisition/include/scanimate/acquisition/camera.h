#pragma once
// Camera backends behind one interface, chosen by URI (docs/cameras.md):
//
//   aravis://DEVICE-ID            GigE Vision / USB3 Vision through libaravis
//   v4l2:///dev/videoN            V4L2 memory-mapped streaming
//   libcamera://CAMERA-ID         libcamera
//   replay:///SESSION?camera=K    a recorded session (core/session.h)
//   sim://?camera=K&...           the live simulated studio (sim/, registered
//                                 by the program: RegisterSimCameraBackend)
//
// In libcamera's PipelineHandler spirit: one abstract CameraSource, one
// factory per URI scheme in a registry, a configuration that comes back
// Valid, Adjusted (with the reason) or Invalid.
//
// The contract every source keeps (a daemon never dies of one camera):
// - Only opening throws (InputError: a bad URI, "no camera found"). Once
//   open, no call throws for a camera's or a file's fault (a lost device, a
//   missing or truncated replayed frame): the fault becomes the source's
//   state() and statistics().last_error, and Grab says kLost.
// - Threads: one thread drives a source (Configure, Start, Stop, Grab, never
//   two at once); uri(), applied(), state() and statistics() may be called
//   from any thread at any time (a status thread reads them while the
//   capture thread grabs).
// - Pixels: the CameraFrame's image owns its pixels (never a view of a
//   driver or stream buffer), so the caller may keep or change it after the
//   next Grab.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "scanimate/core/session.h"

namespace scanimate::acquisition {

enum class TriggerMode {
  kFreeRun,   // the camera runs at its frame rate
  kHardware,  // an external line (CameraSettings::trigger_line) starts each exposure
  kSoftware,  // each Grab sends a software trigger command first
};
std::string_view TriggerModeName(TriggerMode mode);  // "free_run", "hardware", "software"

struct CameraFrame {
  int camera = 0;    // the index given to OpenCamera
  FrameStamp stamp;  // frame_index: the camera's frame id (or the rig frame for
                     // replay/sim); device_timestamp_ns: the camera's clock (0 when
                     // it has none); host_timestamp_ns: CLOCK_REALTIME at arrival
  PixelFormat format = PixelFormat::kBgr8;  // of `image`
  cv::Mat image;  // height x width: CV_8UC3 BGR after debayer/decoding, or CV_8UC1
                  // (mono8, or the raw bayer_bggr8 mosaic when debayer is off)
};

struct CameraSettings {
  std::optional<double> exposure_us;  // unset: leave the camera's value
  std::optional<double> gain_db;      // unset: leave the camera's value
  std::optional<double>
      frame_rate;             // frames per second; unset: the camera's (sim/replay: recorded)
  std::optional<int> width;   // requested frame size (v4l2, libcamera); unset: the device's
  std::optional<int> height;  //
  std::string pixel_format;   // GenICam name for aravis ("Mono8", "BayerRG8", "RGB8");
                              // "": leave the camera's (other backends negotiate)
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line1";  // the hardware trigger source (aravis)
  bool ptp = false;                    // enable IEEE 1588 on the camera (aravis)
  bool debayer = true;                 // Bayer -> BGR8; false: deliver the raw mosaic
  bool packet_resend = true;           // GigE Vision: ask for lost packets again
  int num_buffers = 8;                 // stream buffers (aravis, v4l2, libcamera), 2..64
  double reconnect_initial_s = 0.2;    // first reconnection delay after a loss
  double reconnect_max_s = 5.0;        // the delay doubles up to this
  double loss_timeout_s = 2.0;         // no frame this long while streaming = camera lost

  bool IsValid(std::string* why) const;
};

// What Configure did, libcamera style.
struct SettingsResult {
  enum class Status { kValid, kAdjusted, kInvalid };
  Status status = Status::kValid;
  std::vector<std::string> messages;  // one per adjusted or refused setting
  std::string Summary() const;        // "valid", or "adjusted: a; b" / "invalid: a"
  // Records an adjustment (kValid -> kAdjusted; kInvalid stays).
  void Adjust(std::string message);
  void Refuse(std::string message);  // -> kInvalid
};
// The first step of every backend's Configure: Valid, or Invalid with the
// reason CameraSettings::IsValid gives.
SettingsResult ValidateSettings(const CameraSettings& settings);

enum class CameraState { kStopped, kStreaming, kDisconnected, kReconnecting };
std::string_view CameraStateName(CameraState state);

struct CameraStatistics {
  std::int64_t frames = 0;          // delivered by Grab
  std::int64_t dropped = 0;         // gaps in frame ids, failed/aborted buffers
  std::int64_t incomplete = 0;      // buffers that arrived with missing data
  std::int64_t resent_packets = 0;  // GigE Vision packet resends
  std::int64_t reconnects = 0;      // successful reconnections after a loss
  std::int64_t losses = 0;          // times the camera was lost
  double fps = 0;                   // measured over the last frames delivered
  std::string last_error;           // the most recent loss or failure, "" if none
  // Where the frames stream to, for backends that choose it: GigE Vision's
  // "lo 127.0.0.1:PORT (socket)" (interface, address, receive method); "" else.
  std::string stream_destination;
};

// What one Grab call got.
enum class GrabResult {
  kFrame,    // *frame holds the next frame
  kTimeout,  // no frame within the timeout; the camera streams: call again
  kEnded,    // no more frames: not started, stopped, or a replay or finite
             // simulation at its end (state() kStopped)
  kLost,     // no frame because the camera is lost or failed (state() not
             // kStreaming, statistics().last_error says why); a hardware
             // camera reconnects on later calls, a replay with a missing or
             // broken frame file stays stopped
};
std::string_view GrabResultName(GrabResult result);  // "frame", "timeout", "ended", "lost"

class CameraSource {
 public:
  virtual ~CameraSource();
  virtual std::string uri() const = 0;
  // Applies `settings` (call before Start, or while stopped). Never throws for
  // settings the device refuses: those come back Adjusted or Invalid.
  virtual SettingsResult Configure(const CameraSettings& settings) = 0;
  // The settings as the device took them: exposure, gain and frame rate read
  // back from the camera where it has them, the rest as configured.
  virtual CameraSettings applied() const = 0;
  virtual void Start() = 0;
  virtual void Stop() = 0;
  // The next frame within `timeout` (returns at most a little after it).
  // `*frame` is written only for kFrame. Never throws (see the contract
  // above). After a loss, later calls reconnect with back-off.
  virtual GrabResult Grab(CameraFrame* frame, std::chrono::milliseconds timeout) = 0;
  virtual CameraState state() const = 0;
  virtual CameraStatistics statistics() const = 0;
};

// A URI split into its parts: "scheme://authority/path?k=v&k2=v2".
struct CameraUri {
  std::string text;                          // as given
  std::string scheme;                        // "aravis"
  std::string target;                        // authority + path: "Aravis-Fake-TEST1", "/dev/video0"
  std::map<std::string, std::string> query;  // decoded key=value pairs
  // The query value of `key`, or `fallback`.
  std::string Get(const std::string& key, const std::string& fallback = "") const;
  // Numeric query values; throw InputError naming the URI and key when malformed.
  double GetDouble(const std::string& key, double fallback) const;
  int GetInt(const std::string& key, int fallback) const;
};
// Throws InputError naming the URI when it has no "scheme://" or a malformed query.
CameraUri ParseCameraUri(const std::string& uri);

// The registry: a factory per scheme. The built-in backends (aravis, v4l2,
// libcamera, replay) are always registered; RegisterCameraBackend adds or
// replaces one (sim://, which lives in sim/ and is registered by the
// program; a test double; a new backend). Backend authors derive from
// ReportingCameraSource (camera_backend.h).
struct CameraBackend {
  std::string scheme;
  // Opens the camera; throws InputError naming the URI ("...: no camera found").
  std::function<std::unique_ptr<CameraSource>(const CameraUri& uri, int camera_index)> open;
  // URIs of the cameras attached now; empty for backends that attach nothing.
  std::function<std::vector<std::string>()> discover;
};
void RegisterCameraBackend(CameraBackend backend);
std::vector<std::string> CameraBackendSchemes();  // sorted

// Chooses the backend by the URI's scheme. Throws InputError naming the URI
// for an unknown scheme, a malformed URI, or "no camera found".
std::unique_ptr<CameraSource> OpenCamera(const std::string& uri, int camera_index);
// URIs of every camera attached (aravis, then v4l2, then libcamera).
std::vector<std::string> DiscoverCameras();

}  // namespace scanimate::acquisition
