// sim:// (scanimate/sim/sim_camera.h): camera K of a live simulated studio
// (sim/studio.h). Every sim:// camera
// whose query is the same apart from `camera` shares one StudioSimulation:
// a frame set is rendered once, all views at a time, and each camera takes
// its own view from a small cache of recent frame sets.
#include "scanimate/sim/sim_camera.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "scanimate/acquisition/camera.h"
#include "scanimate/acquisition/camera_backend.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/people.h"
#include "scanimate/sim/studio.h"

namespace scanimate::sim {
namespace {

using acquisition::CameraFrame;
using acquisition::CameraSettings;
using acquisition::CameraSource;
using acquisition::CameraState;
using acquisition::CameraUri;
using acquisition::FpsMeter;
using acquisition::GrabResult;
using acquisition::SettingsResult;
using acquisition::TriggerMode;

using Clock = std::chrono::steady_clock;

const char* const kKeys[] = {"camera", "width",   "height", "performer", "triangles", "fps",
                             "frames", "cameras", "seed",   "bayer",     "rate"};

// One live simulated rig shared by its cameras.
class SharedStudio {
 public:
  SharedStudio(const CameraUri& uri) {
    SimulationOptions options;
    options.rig.width = uri.GetInt("width", 320);
    options.rig.height = uri.GetInt("height", 240);
    options.rig.fps = uri.GetDouble("fps", 25.0);
    options.rig.num_cameras = uri.GetInt("cameras", 8);
    options.num_frames = uri.GetInt("frames", 0);
    options.noise_seed = static_cast<std::uint32_t>(uri.GetInt("seed", 1));
    options.studio.bayer = uri.GetInt("bayer", 0) != 0;
    options.write_template = false;
    std::string why;
    if (!options.IsValid(&why)) throw InputError(uri.text + ": " + why);
    PersonOptions person;
    try {
      person.preset = ParsePersonPreset(uri.Get("performer", "average"));
    } catch (const InputError& error) {
      throw InputError(uri.text + ": performer: " + error.what());
    }
    person.target_triangles = uri.GetInt("triangles", 20000);
    if (!person.IsValid(&why)) throw InputError(uri.text + ": " + why);
    Person performer = GeneratePerson(person);
    WalkOptions walk;
    walk.fps = options.rig.fps;
    walk.shape = performer.shape;
    if (options.num_frames > 0)
      walk.duration_s = std::max(1.0, options.num_frames / walk.fps + 1.0);
    tracking::MotionClip motion;
    try {
      motion = GenerateWalk(walk);
    } catch (const InputError& error) {
      throw InputError(uri.text + ": " + error.what());
    } catch (const std::invalid_argument& error) {
      throw InputError(uri.text + ": " + error.what());
    }
    try {
      simulation_ = std::make_unique<StudioSimulation>(std::move(performer), motion, options);
    } catch (const InputError& error) {  // about the options, not OpenGL: keep its message
      throw InputError(uri.text + ": " + error.what());
    } catch (const std::runtime_error& error) {
      throw InputError(
          uri.text + ": no camera found (the simulated studio needs OpenGL: " + error.what() + ")");
    }
  }

  int num_cameras() const { return simulation_->options().rig.num_cameras; }
  double fps() const { return simulation_->fps(); }
  std::int64_t num_frames() const { return simulation_->num_frames(); }
  PixelFormat pixel_format() const { return simulation_->MakeSessionInfo().pixel_format; }
  const SessionInfo info() const { return simulation_->MakeSessionInfo(); }

  // Starts the shared clock on the first camera's Start.
  Clock::time_point StartTime() {
    std::lock_guard lock(mutex_);
    if (!started_) start_ = Clock::now(), started_ = true;
    return start_;
  }

  // Camera `camera`'s frame of rig frame `frame`, rendering the frame set
  // when it is not cached.
  SimulatedCameraFrame Frame(std::int64_t frame, int camera) {
    std::lock_guard lock(mutex_);
    auto found = cache_.find(frame);
    if (found == cache_.end()) {
      SimulatedFrameSet set;
      simulation_->RenderFrameSet(frame, &set);
      ++renders_;
      found = cache_.emplace(frame, std::move(set)).first;
      while (cache_.size() > 4) cache_.erase(cache_.begin());
    }
    return found->second.cameras.at(static_cast<std::size_t>(camera));
  }

  std::int64_t renders() const {
    std::lock_guard lock(mutex_);
    return renders_;
  }

 private:
  std::unique_ptr<StudioSimulation> simulation_;
  mutable std::mutex mutex_;
  std::map<std::int64_t, SimulatedFrameSet> cache_;
  std::int64_t renders_ = 0;
  bool started_ = false;
  Clock::time_point start_;
};

// Rigs by their query without `camera`, alive while a camera holds them.
std::shared_ptr<SharedStudio> FindStudio(const CameraUri& uri) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<SharedStudio>> studios;
  std::string key;
  for (const auto& [name, value] : uri.query) {
    if (name != "camera") key += name + "=" + value + "&";
  }
  std::lock_guard lock(mutex);
  if (auto studio = studios[key].lock()) return studio;
  auto studio = std::make_shared<SharedStudio>(uri);
  studios[key] = studio;
  return studio;
}

class SimCamera final : public acquisition::ReportingCameraSource {
 public:
  SimCamera(const CameraUri& uri, int camera_index) : uri_(uri), index_(camera_index) {
    for (const auto& [key, value] : uri.query) {
      if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys)) {
        throw InputError(uri.text + ": unknown query key '" + key +
                         "' (camera, width, height, performer, triangles, fps, frames, cameras, "
                         "seed, bayer, rate)");
      }
    }
    const std::string rate = uri.Get("rate", "fps");
    if (rate != "fps" && rate != "fast") {
      throw InputError(uri.text + ": query key 'rate' must be 'fps' or 'fast', not '" + rate + "'");
    }
    fast_ = rate == "fast";
    camera_ = uri.GetInt("camera", 0);
    studio_ = FindStudio(uri);
    if (camera_ < 0 || camera_ >= studio_->num_cameras()) {
      throw InputError(uri.text + ": no camera found (the simulated rig has cameras 0.." +
                       std::to_string(studio_->num_cameras() - 1) + ")");
    }
    applied_.frame_rate = studio_->fps();
  }

  std::string uri() const override { return uri_.text; }

  SettingsResult Configure(const CameraSettings& settings) override {
    SettingsResult result = ValidateSettings(settings);
    if (result.status == SettingsResult::Status::kInvalid) return result;
    std::lock_guard lock(mutex_);
    settings_ = settings;
    if (settings.exposure_us || settings.gain_db)
      result.Adjust("the simulated studio fixes exposure and gain");
    if (settings.frame_rate && std::abs(*settings.frame_rate - studio_->fps()) > 1e-9) {
      result.Adjust("the simulated rig runs at " + std::to_string(studio_->fps()) +
                    " fps (set fps= in the URI)");
    }
    const SessionInfo info = studio_->info();
    if (settings.width && (*settings.width != info.width || *settings.height != info.height)) {
      result.Adjust("the simulated rig's frames are " + std::to_string(info.width) + "x" +
                    std::to_string(info.height) + " (set width= and height= in the URI)");
    }
    if (settings.trigger == TriggerMode::kHardware)
      result.Refuse("the simulated rig runs free only");
    applied_ = settings;  // under mutex_, held above
    applied_.exposure_us.reset();
    applied_.gain_db.reset();
    applied_.frame_rate = studio_->fps();
    applied_.width = info.width;
    applied_.height = info.height;
    applied_.pixel_format = std::string(PixelFormatName(info.pixel_format));
    return result;
  }

  void Start() override {
    start_ = studio_->StartTime();
    std::lock_guard lock(mutex_);
    state_ = CameraState::kStreaming;
  }
  void Stop() override {
    std::lock_guard lock(mutex_);
    state_ = CameraState::kStopped;
  }

  GrabResult Grab(CameraFrame* frame, std::chrono::milliseconds timeout) override {
    if (state() != CameraState::kStreaming) return GrabResult::kEnded;
    const auto deadline = Clock::now() + timeout;
    while (true) {
      if (studio_->num_frames() > 0 && next_ >= studio_->num_frames()) {
        SetState(CameraState::kStopped);
        return GrabResult::kEnded;
      }
      if (!fast_) {
        const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(next_ / studio_->fps()));
        if (due > deadline) {
          std::this_thread::sleep_until(deadline);
          return GrabResult::kTimeout;
        }
        std::this_thread::sleep_until(due);
      }
      SimulatedCameraFrame simulated;
      try {
        simulated = studio_->Frame(next_, camera_);
      } catch (const std::exception& error) {  // the renderer failed: this camera stops
        ReportFailure(uri_.text + ": frame " + std::to_string(next_) + ": " + error.what());
        return GrabResult::kLost;
      }
      ++next_;
      std::lock_guard lock(mutex_);
      if (!simulated.fate.delivered || simulated.image.empty()) {
        ++statistics_.dropped;  // the fault model dropped it
        if (Clock::now() >= deadline) return GrabResult::kTimeout;
        continue;
      }
      PixelFormat format = studio_->pixel_format();
      cv::Mat image = simulated.image.clone();  // the caller's own: the cache keeps its copy
      if (format == PixelFormat::kBayerBggr8 && settings_.debayer) {
        cv::cvtColor(simulated.image, image, cv::COLOR_BayerRG2BGR);
        format = PixelFormat::kBgr8;
      }
      ++statistics_.frames;
      fps_.Tick(Clock::now());
      statistics_.fps = fps_.fps();
      frame->camera = index_;
      frame->stamp = simulated.fate.stamp;  // the fault model's simulated clocks
      frame->format = format;
      frame->image = std::move(image);
      return GrabResult::kFrame;
    }
  }

 private:
  const CameraUri uri_;
  const int index_;
  int camera_ = 0;
  bool fast_ = false;
  std::shared_ptr<SharedStudio> studio_;
  Clock::time_point start_;
  std::int64_t next_ = 0;
  FpsMeter fps_;
  CameraSettings settings_;
};

}  // namespace

void RegisterSimCameraBackend() {
  acquisition::RegisterCameraBackend(
      {"sim",
       [](const CameraUri& uri, int camera_index) -> std::unique_ptr<CameraSource> {
         return std::make_unique<SimCamera>(uri, camera_index);
       },
       nullptr});
}

}  // namespace scanimate::sim
