#include <cmath>
#include <exception>
#include <sstream>
#include <thread>

#include "backends.h"

namespace scanimate::acquisition::internal {
namespace {

// A wait for a buffer lasts at most this long, so a silent camera is
// noticed as lost within loss_timeout_s even under a long Grab timeout.
constexpr std::chrono::milliseconds kWaitSlice{200};

std::string Seconds(double seconds) {
  std::ostringstream out;
  out << std::round(seconds * 10) / 10;
  return out.str();
}

}  // namespace

SettingsResult HardwareCameraSource::Configure(const CameraSettings& settings) {
  SettingsResult result = ValidateSettings(settings);
  if (result.status == SettingsResult::Status::kInvalid) return result;
  settings_ = settings;
  CheckSettings(&result);
  if (!device_open()) {
    result.Adjust("camera is disconnected; the settings apply when it reconnects");
    return result;
  }
  ApplySettings(&result);
  return result;
}

void HardwareCameraSource::Start() {
  started_ = true;
  if (!device_open()) return;  // reconnects on Grab
  std::string why;
  if (StartStream(&why)) {
    Streaming();
  } else {
    Lose("start failed: " + why);
  }
}

void HardwareCameraSource::Stop() {
  started_ = false;
  StopStream();
  SetState(CameraState::kStopped);
}

void HardwareCameraSource::Shutdown() {
  StopStream();
  CloseDevice(/*lost=*/false);
}

GrabResult HardwareCameraSource::Grab(CameraFrame* frame, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  if (!started_) return GrabResult::kEnded;
  while (true) {
    if (!streaming()) {
      if (Clock::now() >= backoff_.next_attempt()) {
        TryReconnect();
        if (streaming()) continue;
      }
      std::this_thread::sleep_until(std::min(deadline, backoff_.next_attempt()));
      if (Clock::now() >= deadline) return GrabResult::kLost;
      continue;
    }
    std::string why;
    if (!BeforeWait(&why)) {
      Lose(why);
      continue;
    }
    Wait got = Wait::kNothing;
    try {
      got = WaitForFrame(std::min(deadline, Clock::now() + kWaitSlice), frame, &why);
    } catch (const std::exception& error) {  // a malformed buffer (OpenCV): the camera's fault
      got = Wait::kLost;
      why = std::string("cannot read a frame: ") + error.what();
    }
    switch (got) {
      case Wait::kFrame:
        return GrabResult::kFrame;
      case Wait::kLost:
        Lose(why);
        continue;
      case Wait::kNothing:
      case Wait::kSkipped:
        break;
    }
    const double silent = std::chrono::duration<double>(Clock::now() - last_frame_).count();
    if (silent > settings_.loss_timeout_s) {
      Lose("no frame for " + Seconds(silent) + " s");
      continue;
    }
    if (Clock::now() >= deadline) return GrabResult::kTimeout;
  }
}

void HardwareCameraSource::RecordFrameLocked(std::int64_t gap) {
  const auto now = Clock::now();
  if (gap > 0) statistics_.dropped += gap;
  ++statistics_.frames;
  fps_.Tick(now);
  statistics_.fps = fps_.fps();
  last_frame_ = now;
}

void HardwareCameraSource::Streaming() {
  last_frame_ = Clock::now();
  std::lock_guard lock(mutex_);
  fps_.Reset();
  state_ = CameraState::kStreaming;
}

void HardwareCameraSource::Lose(const std::string& reason) {
  ReportLoss(uri_.text + ": " + reason);
  CloseDevice(/*lost=*/true);
  backoff_.Lost(settings_);
}

void HardwareCameraSource::TryReconnect() {
  SetState(CameraState::kReconnecting);
  std::string why;
  if (OpenDevice(&why)) {
    SettingsResult ignored;  // reported when first configured
    ApplySettings(&ignored);
    if (StartStream(&why)) {
      Streaming();
      ReportReconnected();
      return;
    }
    CloseDevice(/*lost=*/false);
  }
  ReportReconnectFailed(uri_.text + ": reconnect failed: " + why);
  backoff_.Failed(settings_);
}

}  // namespace scanimate::acquisition::internal
