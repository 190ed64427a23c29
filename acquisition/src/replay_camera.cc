// replay:///SESSION?camera=K[&rate=recorded|fast][&loop=1][&epoch=NS]: a
// recorded session (core/session.h) played back as a camera. K is a camera
// index or name. Frames come in order with their recorded FrameStamp; with
// `epoch` (CLOCK_REALTIME nanoseconds) the first frame is due at that moment
// and every stamp is moved by the same amount, so that replays in several
// processes given one epoch run in step and their stamps read as now (the
// live chain's latency is measured from them). A frame whose
// file is missing or unreadable stops the replay (kLost, last_error names
// the file and frame): the session is broken, and no retry mends it.
#include <cerrno>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "backends.h"
#include "scanimate/core/error.h"

namespace scanimate::acquisition::internal {
namespace {

using Clock = std::chrono::steady_clock;

class ReplayCamera final : public ReportingCameraSource {
 public:
  ReplayCamera(const CameraUri& uri, int camera_index)
      : uri_(uri), index_(camera_index), reader_(OpenReader(uri)) {
    const std::string camera = uri.Get("camera", "0");
    session_camera_ = reader_.CameraIndex(camera);
    if (session_camera_ < 0) {
      char* end = nullptr;
      const long k = std::strtol(camera.c_str(), &end, 10);
      if (!camera.empty() && *end == '\0' && k >= 0 && k < reader_.num_cameras()) {
        session_camera_ = static_cast<int>(k);
      }
    }
    if (session_camera_ < 0) {
      throw InputError(uri.text + ": no camera found (the session has no camera '" + camera +
                       "'; it has " + std::to_string(reader_.num_cameras()) + ")");
    }
    const std::string rate = uri.Get("rate", "recorded");
    if (rate != "recorded" && rate != "fast") {
      throw InputError(uri.text + ": query key 'rate' must be 'recorded' or 'fast', not '" + rate +
                       "'");
    }
    fast_ = rate == "fast";
    loop_ = uri.GetInt("loop", 0) != 0;
    for (const auto& [key, value] : uri.query) {
      if (key != "camera" && key != "rate" && key != "loop" && key != "epoch") {
        throw InputError(uri.text + ": unknown query key '" + key +
                         "' (camera, rate, loop, epoch)");
      }
    }
    if (uri.query.count("epoch")) {
      if (fast_) throw InputError(uri.text + ": 'epoch' paces the replay; it needs rate=recorded");
      epoch_ns_ = ParseEpoch(uri);
    }
    if (reader_.frames(session_camera_).empty()) {
      throw InputError(uri.text + ": no camera found (camera " + std::to_string(session_camera_) +
                       " recorded no frames)");
    }
  }

  std::string uri() const override { return uri_.text; }

  SettingsResult Configure(const CameraSettings& settings) override {
    SettingsResult result = ValidateSettings(settings);
    if (result.status == SettingsResult::Status::kInvalid) return result;
    settings_ = settings;
    if (settings.exposure_us || settings.gain_db)
      result.Adjust("a replay keeps the recorded exposure and gain");
    if (settings.width &&
        (*settings.width != reader_.info().width || *settings.height != reader_.info().height)) {
      result.Adjust("a replay keeps the recorded frame size " +
                    std::to_string(reader_.info().width) + "x" +
                    std::to_string(reader_.info().height));
    }
    if (settings.trigger != TriggerMode::kFreeRun) result.Refuse("a replay runs free only");
    if (settings.ptp) result.Adjust("ptp: a replay has the recorded timestamps");
    CameraSettings applied = settings;
    applied.exposure_us.reset();
    applied.gain_db.reset();
    applied.width = reader_.info().width;
    applied.height = reader_.info().height;
    if (!settings.frame_rate) applied.frame_rate = reader_.info().fps;
    applied.pixel_format = std::string(PixelFormatName(reader_.info().pixel_format));
    SetApplied(std::move(applied));
    return result;
  }

  void Start() override {
    start_ = Clock::now();
    next_ = 0;
    loops_ = 0;
    if (epoch_ns_) SkipFramesAlreadyPast();
    SetState(CameraState::kStreaming);
  }
  void Stop() override { SetState(CameraState::kStopped); }

  GrabResult Grab(CameraFrame* frame, std::chrono::milliseconds timeout) override {
    if (state() != CameraState::kStreaming) return GrabResult::kEnded;
    const auto& frames = reader_.frames(session_camera_);
    if (next_ >= frames.size()) {
      if (!loop_) {
        SetState(CameraState::kStopped);
        return GrabResult::kEnded;
      }
      next_ = 0;
      ++loops_;
    }
    // Where frame next_ falls on the wall clock.
    const FrameStamp& first = frames.front();
    const FrameStamp& last = frames.back();
    const double period = Period();
    const std::int64_t span_ns =
        last.host_timestamp_ns - first.host_timestamp_ns + static_cast<std::int64_t>(period * 1e9);
    const std::int64_t span_frames = last.frame_index - first.frame_index + 1;
    FrameStamp stamp = frames[next_];
    stamp.frame_index += loops_ * span_frames;
    stamp.host_timestamp_ns += loops_ * span_ns;
    stamp.device_timestamp_ns += loops_ * span_ns;
    if (!fast_) {
      const double offset_s = OffsetSeconds(stamp, first, period);
      auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(offset_s));
      if (epoch_ns_) {  // due on the wall clock, waited for on the steady one
        const std::int64_t due_ns = *epoch_ns_ + static_cast<std::int64_t>(offset_s * 1e9);
        const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count();
        due = Clock::now() + std::chrono::nanoseconds(due_ns - now_ns);
      }
      const auto deadline = Clock::now() + timeout;
      if (due > deadline) {
        std::this_thread::sleep_until(deadline);
        return GrabResult::kTimeout;
      }
      std::this_thread::sleep_until(due);
    }
    if (epoch_ns_) {  // after the pacing, which reads the recorded stamps
      const std::int64_t shift = *epoch_ns_ - first.host_timestamp_ns;
      stamp.host_timestamp_ns += shift;
      stamp.device_timestamp_ns += shift;
    }
    cv::Mat image;
    try {
      image = reader_.ReadFrame(session_camera_, next_);
    } catch (const std::exception& error) {  // InputError, or OpenCV's on a broken file
      ReportFailure(uri_.text + ": frame " + std::to_string(frames[next_].frame_index) + ": " +
                    error.what());
      return GrabResult::kLost;
    }
    PixelFormat format = reader_.info().pixel_format;
    if (format == PixelFormat::kBayerBggr8 && settings_.debayer) {
      cv::Mat bgr;
      cv::cvtColor(image, bgr, cv::COLOR_BayerRG2BGR);
      image = bgr;
      format = PixelFormat::kBgr8;
    }
    std::lock_guard lock(mutex_);
    if (next_ > 0 || loops_ > 0) {
      const std::int64_t previous = next_ > 0 ? frames[next_ - 1].frame_index + loops_ * span_frames
                                              : last.frame_index + (loops_ - 1) * span_frames;
      if (stamp.frame_index > previous + 1) statistics_.dropped += stamp.frame_index - previous - 1;
    }
    ++next_;
    ++statistics_.frames;
    fps_.Tick(Clock::now());
    statistics_.fps = fps_.fps();
    frame->camera = index_;
    frame->stamp = stamp;
    frame->format = format;
    frame->image = std::move(image);
    return GrabResult::kFrame;
  }

 private:
  static SessionReader OpenReader(const CameraUri& uri) {
    if (uri.target.empty())
      throw InputError(uri.text + ": expected replay:///path/to/session?camera=K");
    try {
      return SessionReader(uri.target);
    } catch (const InputError& error) {
      throw InputError(uri.text + ": no camera found (" + error.what() + ")");
    }
  }

  // The query's epoch: a count of nanoseconds, 0 .. about the year 2262.
  static std::int64_t ParseEpoch(const CameraUri& uri) {
    const std::string text = uri.Get("epoch", "");
    char* end = nullptr;
    errno = 0;
    const long long value = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || errno == ERANGE || value < 0) {
      throw InputError(uri.text +
                       ": query key 'epoch' must be CLOCK_REALTIME nanoseconds (a "
                       "non-negative integer), not '" +
                       text + "'");
    }
    return value;
  }

  double Period() const {
    return 1.0 / (settings_.frame_rate ? *settings_.frame_rate : reader_.info().fps);
  }

  // When a stamp is due, in seconds after the first frame's.
  double OffsetSeconds(const FrameStamp& stamp, const FrameStamp& first, double period) const {
    if (settings_.frame_rate)
      return static_cast<double>(stamp.frame_index - first.frame_index) * period;
    return static_cast<double>(stamp.host_timestamp_ns - first.host_timestamp_ns) * 1e-9;
  }

  // A camera started after its epoch (a daemon restarted mid-take) goes on
  // from the frame due now, as a physical one would, instead of sending the
  // past in a late burst. The frames it skips are not its drops: it cannot
  // tell which of them a daemon before it sent, and the loss is counted
  // downstream (the tracker's incomplete frame sets).
  void SkipFramesAlreadyPast() {
    const auto& frames = reader_.frames(session_camera_);
    const double period = Period();
    const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
    const double late_s = static_cast<double>(now_ns - *epoch_ns_) * 1e-9;
    if (late_s <= period) return;
    const double span_s = OffsetSeconds(frames.back(), frames.front(), period) + period;
    if (loop_) loops_ = static_cast<std::int64_t>(late_s / span_s);
    const double into_pass_s = late_s - static_cast<double>(loops_) * span_s;
    while (next_ < frames.size() &&
           OffsetSeconds(frames[next_], frames.front(), period) < into_pass_s - 0.5 * period)
      ++next_;
  }

  const CameraUri uri_;
  const int index_;
  SessionReader reader_;
  int session_camera_ = -1;
  bool fast_ = false;
  bool loop_ = false;
  std::optional<std::int64_t> epoch_ns_;
  CameraSettings settings_;
  Clock::time_point start_;
  std::size_t next_ = 0;
  std::int64_t loops_ = 0;
  FpsMeter fps_;
};

}  // namespace

std::unique_ptr<CameraSource> OpenReplayCamera(const CameraUri& uri, int camera_index) {
  return std::make_unique<ReplayCamera>(uri, camera_index);
}

}  // namespace scanimate::acquisition::internal
