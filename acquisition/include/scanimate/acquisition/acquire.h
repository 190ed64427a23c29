#pragma once
// The acquire daemon's logic: the cameras of one capture host, a silhouette
// per frame, published as `sil` messages (net/wire.h) on a ZeroMQ PUB
// socket, with per-camera status on a control socket (a ROUTER answering
// REQ clients). `scanimate acquire` is a thin main around AcquireDaemon
// (docs/acquire.md). A camera's failure is that camera's state in the
// status, never the daemon's end.
//
//   AcquireDaemon daemon(ReadAcquireConfig("acquire.yaml"));
//   daemon.Run(stop_flag, on_ready, on_watchdog);
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "scanimate/acquisition/acquire_config.h"
#include "scanimate/acquisition/camera.h"

namespace scanimate::acquisition {

struct CameraStatus {
  std::string name;
  std::string uri;
  CameraState state = CameraState::kStopped;
  CameraStatistics camera;     // from the backend: frames, drops, reconnects
  std::int64_t published = 0;  // silhouettes sent
  std::int64_t extraction_failures = 0;
  std::int64_t grab_failures = 0;  // frames the backend failed on (e.g. a damaged replay frame)
  // The most recent failure: the daemon's (a frame Grab threw on, a frame
  // of the wrong size) or the backend's (a loss); "" if none.
  std::string last_error;
  double fps = 0;         // silhouettes per second, recent
  double latency_ms = 0;  // host time from frame arrival to publishing, recent
};

class AcquireDaemon {
 public:
  // Opens the cameras, loads the plates and binds both sockets. Throws
  // InputError naming the camera, file or endpoint at fault.
  explicit AcquireDaemon(const AcquireConfig& config);
  ~AcquireDaemon();
  AcquireDaemon(const AcquireDaemon&) = delete;
  AcquireDaemon& operator=(const AcquireDaemon&) = delete;

  // The bound endpoints (with the port the system chose for "tcp://...:*").
  std::string publish_endpoint() const;
  std::string control_endpoint() const;

  // Streams until `stop` becomes true: every camera on its own thread,
  // publishing and control on this one. on_ready runs once everything is
  // streaming, on_alive every watchdog interval while the loop turns.
  // First it waits (up to 5 s) for every camera's first frame and throws
  // InputError naming `cameras[i].background` when one's size differs from
  // its plate.
  void Run(const std::atomic<bool>& stop, const std::function<void()>& on_ready = {},
           const std::function<void()>& on_alive = {});

  std::vector<CameraStatus> Status() const;
  // The control socket's answer to "status": JSON {"host", "cameras": [...]}.
  std::string StatusJson() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::acquisition
