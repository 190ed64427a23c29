#pragma once
// Internal: the built-in backends' factories and helpers they share.
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "scanimate/acquisition/camera.h"

namespace scanimate::acquisition::internal {

std::unique_ptr<CameraSource> OpenAravisCamera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverAravisCameras();
std::unique_ptr<CameraSource> OpenV4l2Camera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverV4l2Cameras();
std::unique_ptr<CameraSource> OpenLibcameraCamera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverLibcameraCameras();
std::unique_ptr<CameraSource> OpenReplayCamera(const CameraUri& uri, int camera_index);
std::unique_ptr<CameraSource> OpenSimCamera(const CameraUri& uri, int camera_index);

// CLOCK_REALTIME in nanoseconds (the host timestamp of every backend).
std::int64_t HostNowNs();

// The state and statistics a backend reports, behind one mutex, with the two
// CameraSource getters that read them. Backends derive from it.
class ReportingCameraSource : public CameraSource {
 public:
  CameraState state() const override;
  CameraStatistics statistics() const override;

 protected:
  void SetState(CameraState state);
  // The camera was lost (`message` names it and why): counted, disconnected.
  void ReportLoss(const std::string& message);
  // A reconnection attempt succeeded (counted) or failed (disconnected).
  void ReportReconnected();
  void ReportReconnectFailed(const std::string& message);

  mutable std::mutex mutex_;  // guards state_, statistics_ and what a backend adds
  CameraState state_ = CameraState::kStopped;
  CameraStatistics statistics_;
};

// Measured frame rate over the last few deliveries.
class FpsMeter {
 public:
  void Tick(std::chrono::steady_clock::time_point now);
  double fps() const;
  void Reset() { times_.clear(); }

 private:
  std::deque<std::chrono::steady_clock::time_point> times_;
};

// When a lost camera is tried again: first after reconnect_initial_s, then
// after delays doubling up to reconnect_max_s (BackoffDelay).
class ReconnectBackoff {
 public:
  using Clock = std::chrono::steady_clock;
  // The camera was just lost: the first attempt is due after the initial delay.
  void Lost(const CameraSettings& settings);
  // An attempt failed: the next one is due after a longer delay.
  void Failed(const CameraSettings& settings);
  Clock::time_point next_attempt() const { return next_attempt_; }

 private:
  int attempt_ = 0;
  Clock::time_point next_attempt_ = Clock::now();
};

}  // namespace scanimate::acquisition::internal
