#pragma once
// Internal: the built-in backends' factories, and the base the hardware
// backends (aravis, v4l2, libcamera) share.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "scanimate/acquisition/camera.h"
#include "scanimate/acquisition/camera_backend.h"

namespace scanimate::acquisition::internal {

std::unique_ptr<CameraSource> OpenAravisCamera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverAravisCameras();
std::unique_ptr<CameraSource> OpenV4l2Camera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverV4l2Cameras();
std::unique_ptr<CameraSource> OpenLibcameraCamera(const CameraUri& uri, int camera_index);
std::vector<std::string> DiscoverLibcameraCameras();
std::unique_ptr<CameraSource> OpenReplayCamera(const CameraUri& uri, int camera_index);

// What a hardware camera has in common, written once: the Configure
// prologue (validation, refusals known without the device, settings kept
// for a reconnection), Start and Stop, the grab loop that notices a silent
// camera as lost, and reconnection with back-off. A backend supplies the
// device calls below; none of them throws once the source is open.
class HardwareCameraSource : public ReportingCameraSource {
 public:
  std::string uri() const final { return uri_.text; }
  SettingsResult Configure(const CameraSettings& settings) final;
  void Start() final;
  void Stop() final;
  GrabResult Grab(CameraFrame* frame, std::chrono::milliseconds timeout) final;

 protected:
  using Clock = std::chrono::steady_clock;
  // What one wait for a buffer got.
  enum class Wait {
    kFrame,    // *frame filled (the backend called RecordFrameLocked)
    kNothing,  // no buffer before `until`
    kSkipped,  // a buffer the backend counted as incomplete or dropped
    kLost,     // the device failed; *why says how
  };

  HardwareCameraSource(CameraUri uri, int camera_index)
      : uri_(std::move(uri)), index_(camera_index) {}
  // Derived destructors call this: it stops the stream and closes the
  // device (a base destructor cannot reach the backend's overrides).
  void Shutdown();

  // Refusals and adjustments known without the device (trigger modes or
  // clocks the backend lacks). settings() is already the new settings.
  virtual void CheckSettings(SettingsResult* /*result*/) {}
  virtual bool device_open() const = 0;
  virtual bool OpenDevice(std::string* why) = 0;
  // Applies settings() to the open device, recording what it adjusted or
  // refused, and sets applied_.
  virtual void ApplySettings(SettingsResult* result) = 0;
  virtual bool StartStream(std::string* why) = 0;
  virtual bool streaming() const = 0;
  virtual void StopStream() = 0;
  // Stops the stream and closes the device. `lost`: the device is gone, so
  // wait for no answer from it.
  virtual void CloseDevice(bool lost) = 0;
  // Before each wait: false, saying why, when the device is known to be
  // lost (a disconnect signal) or a per-frame command failed (a trigger).
  virtual bool BeforeWait(std::string* /*why*/) { return true; }
  virtual Wait WaitForFrame(Clock::time_point until, CameraFrame* frame, std::string* why) = 0;

  // A frame delivered after `gap` missing ones: counted, the frame rate
  // measured, the silence clock reset. Call with mutex_ held.
  void RecordFrameLocked(std::int64_t gap);
  const CameraSettings& settings() const { return settings_; }
  const CameraUri& camera_uri() const { return uri_; }
  int camera_index() const { return index_; }

 private:
  void Streaming();  // a stream just started
  void Lose(const std::string& reason);
  void TryReconnect();

  const CameraUri uri_;
  const int index_;
  CameraSettings settings_;
  bool started_ = false;
  Clock::time_point last_frame_;
  ReconnectBackoff backoff_;
  FpsMeter fps_;
};

}  // namespace scanimate::acquisition::internal
