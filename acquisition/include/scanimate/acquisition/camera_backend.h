#pragma once
// For authors of a camera backend (a CameraSource registered with
// RegisterCameraBackend, camera.h): the state and statistics every source
// reports, measured frame rate, reconnection back-off and the host clock.
// The built-in backends use them too.
#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>

#include "scanimate/acquisition/camera.h"

namespace scanimate::acquisition {

// CLOCK_REALTIME in nanoseconds (the host timestamp of every backend).
std::int64_t HostNowNs();

// The state and statistics a backend reports, behind one mutex, with the
// CameraSource getters that read them from any thread. Backends derive
// from it and change state_ and statistics_ only under mutex_.
class ReportingCameraSource : public CameraSource {
 public:
  CameraState state() const override;
  CameraStatistics statistics() const override;
  CameraSettings applied() const override;

 protected:
  void SetState(CameraState state);
  void SetApplied(CameraSettings applied);
  // The camera was lost (`message` names it and why): counted, disconnected.
  void ReportLoss(const std::string& message);
  // A fault the source does not recover from (a replayed frame's file is
  // missing): counted as a loss, stopped, `message` kept as last_error.
  void ReportFailure(const std::string& message);
  // A reconnection attempt succeeded (counted) or failed (disconnected).
  void ReportReconnected();
  void ReportReconnectFailed(const std::string& message);

  mutable std::mutex mutex_;  // guards state_, statistics_, applied_ and what a backend adds
  CameraState state_ = CameraState::kStopped;
  CameraStatistics statistics_;
  CameraSettings applied_;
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
// after delays doubling up to reconnect_max_s (BackoffDelay, negotiation.h).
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

}  // namespace scanimate::acquisition
