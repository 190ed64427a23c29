#include "scanimate/acquisition/recorder.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "scanimate/core/camera.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"

namespace scanimate::acquisition {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

bool RecordOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (output_folder.empty()) return fail("record: no output folder");
  if (frames < 0) return fail("record: frames must not be negative");
  // Written as !(x >= 0) so that NaN is refused too (it once meant "forever").
  if (!(duration_s >= 0 && std::isfinite(duration_s)))
    return fail("record: duration must be finite and not negative");
  if (!(assumed_fps > 0 && assumed_fps <= 1000))
    return fail("record: assumed fps must be in (0, 1000]");
  return true;
}

double MeasureDiskWriteSpeed(const fs::path& folder, std::size_t bytes) {
  const fs::path file = folder / (".scanimate-disk-check-" + std::to_string(getpid()));
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0)
    throw InputError(folder.string() + ": cannot write a disk test file: " + std::strerror(errno));
  std::vector<char> block(1 << 20);
  for (std::size_t i = 0; i < block.size(); ++i)
    block[i] = static_cast<char>(i * 2654435761u >> 24);
  const auto start = Clock::now();
  std::size_t written = 0;
  bool ok = true;
  while (ok && written < bytes) {
    const ssize_t n = ::write(fd, block.data(), std::min(block.size(), bytes - written));
    ok = n > 0;
    if (ok) written += static_cast<std::size_t>(n);
  }
  ok = ok && ::fsync(fd) == 0;
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  ::close(fd);
  ::unlink(file.c_str());
  if (!ok) throw InputError(folder.string() + ": the disk test write failed (disk full?)");
  return written / 1e6 / std::max(seconds, 1e-6);
}

RecordSummary Record(const AcquireConfig& config, const RecordOptions& options,
                     const std::atomic<bool>& stop) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  const std::string where = config.source.string();
  // Validate first, create last: the inputs and the output before any camera.
  std::error_code exists_error;
  if (fs::exists(options.output_folder, exists_error) &&
      !fs::is_empty(options.output_folder, exists_error)) {
    throw InputError(options.output_folder.string() + ": already exists and is not empty");
  }
  if (!options.calibration.empty()) {
    if (!fs::is_regular_file(options.calibration, exists_error)) {
      throw InputError(options.calibration.string() +
                       ": missing (the calibration to store with the session)");
    }
    // The file stored is one every offline tool will read: check it now.
    const Calibration calibration = ReadCalibration(options.calibration);
    for (const AcquireCameraConfig& camera : config.cameras) {
      const bool found =
          std::any_of(calibration.cameras.begin(), calibration.cameras.end(),
                      [&](const scanimate::Camera& c) { return c.name == camera.name; });
      if (!found) {
        throw InputError(options.calibration.string() + ": has no camera '" + camera.name +
                         "' (recorded from " + where + ")");
      }
    }
  }

  struct Camera {
    const AcquireCameraConfig* config;
    std::unique_ptr<CameraSource> source;
    std::unique_ptr<SilhouetteExtractor> extractor;
    CameraFrame first;
    cv::Size plate_size;
  };
  std::vector<Camera> cameras;
  for (const AcquireCameraConfig& camera_config : config.cameras) {
    Camera camera{
        &camera_config, OpenCamera(camera_config.uri, camera_config.rig_index), nullptr, {}, {}};
    const SettingsResult result = camera.source->Configure(camera_config.settings);
    if (result.status == SettingsResult::Status::kInvalid) {
      throw InputError(where + ": camera " + camera_config.name + ": " + result.Summary());
    }
    if (options.write_masks) {
      std::string why;
      const cv::Mat plate = ReadImageFile(camera_config.background, ImageColour::kBgr, &why);
      if (plate.empty()) {
        throw InputError(where + ": camera " + camera_config.name + ": background " +
                         camera_config.background.string() + " is missing or not an image (" + why +
                         ")");
      }
      camera.extractor = std::make_unique<SilhouetteExtractor>(plate, config.silhouette);
      camera.plate_size = plate.size();
    }
    cameras.push_back(std::move(camera));
  }
  // The first frame of every camera fixes the session's frame size.
  for (Camera& camera : cameras) camera.source->Start();
  SessionInfo info;
  info.rig = config.host;
  info.has_masks = options.write_masks;
  for (Camera& camera : cameras) {
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (camera.source->Grab(&camera.first, std::chrono::milliseconds(200)) !=
           GrabResult::kFrame) {
      if (Clock::now() > deadline || stop.load()) {
        throw InputError(where + ": camera " + camera.config->name + " (" + camera.config->uri +
                         ") delivered no frame within 10 s");
      }
    }
    // Colour, grey or the raw Bayer mosaic are stored as delivered;
    // silhouettes are extracted from colour frames only.
    if (camera.extractor && camera.first.image.type() != CV_8UC3) {
      throw InputError(where + ": camera " + camera.config->name +
                       ": the recorder needs colour frames to extract silhouettes");
    }
    // A plate of another size is a config error, found before the session
    // folder exists (as the acquire daemon does at start-up).
    if (camera.extractor && camera.first.image.size() != camera.plate_size) {
      const std::size_t index = static_cast<std::size_t>(&camera - cameras.data());
      throw InputError(
          where + ": cameras[" + std::to_string(index) +
          "].background: " + camera.config->background.string() + " is " +
          std::to_string(camera.plate_size.width) + "x" + std::to_string(camera.plate_size.height) +
          ", camera " + camera.config->name + " delivers " +
          std::to_string(camera.first.image.cols) + "x" + std::to_string(camera.first.image.rows));
    }
    if (info.cameras.empty()) {
      info.width = camera.first.image.cols;
      info.height = camera.first.image.rows;
      info.pixel_format = camera.first.format;
    } else if (camera.first.format != info.pixel_format) {
      throw InputError(where + ": camera " + camera.config->name + " delivers " +
                       std::string(PixelFormatName(camera.first.format)) + ", the others " +
                       std::string(PixelFormatName(info.pixel_format)));
    } else if (camera.first.image.cols != info.width || camera.first.image.rows != info.height) {
      throw InputError(where + ": camera " + camera.config->name + " delivers " +
                       std::to_string(camera.first.image.cols) + "x" +
                       std::to_string(camera.first.image.rows) + ", the others " +
                       std::to_string(info.width) + "x" + std::to_string(info.height));
    }
    info.cameras.push_back(camera.config->name);
    info.notes["uri_" + camera.config->name] = camera.config->uri;
  }
  double fps = options.assumed_fps;
  for (const AcquireCameraConfig& camera : config.cameras) {
    if (camera.settings.frame_rate) fps = std::max(fps, *camera.settings.frame_rate);
  }
  info.fps = fps;

  RecordSummary summary;
  const fs::path parent = fs::absolute(options.output_folder).parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (options.check_disk) {
    // What the session format makes of each camera's first frame (and its
    // silhouette), at the rig's rate: the real ratio, not a guess.
    double bytes_per_frame_set = 0;
    for (Camera& camera : cameras) {
      cv::Mat mask;
      if (camera.extractor && !camera.extractor->Extract(camera.first.image, &mask))
        mask = cv::Mat::zeros(camera.first.image.size(), CV_8UC1);
      bytes_per_frame_set +=
          static_cast<double>(StoredFrameBytes(camera.first.image, info.pixel_format, mask));
    }
    summary.disk.required_mb_s = bytes_per_frame_set * fps / 1e6;
    summary.disk.measured_mb_s = MeasureDiskWriteSpeed(parent);
    if (!summary.disk.enough()) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "the disk writes %.1f MB/s, the rig needs %.1f MB/s (with a 1.5x margin)",
                    summary.disk.measured_mb_s, summary.disk.required_mb_s);
      throw InputError(parent.string() + ": " + text + "; refusing to record");
    }
  }

  SessionWriter writer(options.output_folder, info);
  if (!options.calibration.empty())
    fs::copy_file(options.calibration, writer.folder() / "calibration.yaml");
  std::mutex failure_mutex;
  const auto start = Clock::now();
  const auto end = options.duration_s > 0
                       ? start + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(options.duration_s))
                       : Clock::time_point::max();
  std::atomic<bool> failed{false};
  std::string failure;
  std::vector<std::int64_t> grab_failures(cameras.size(), 0);
  std::vector<std::string> last_errors(cameras.size());
  // A camera's failure is that camera's, not the recording's: a backend that
  // throws (breaking its no-throw contract) loses the frame and is tried
  // again; one that stops (a replay at a damaged frame) ends its own part.
  // Both are reported at the end. Only the writer's failures (disk full)
  // stop the recording.
  auto grab = [&](int c, CameraFrame* frame) {
    try {
      return cameras[c].source->Grab(frame, std::chrono::milliseconds(200)) == GrabResult::kFrame;
    } catch (const std::exception& e) {
      ++grab_failures[c];
      last_errors[c] = e.what();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return false;
    }
  };
  auto record_camera = [&](int c) {
    Camera& camera = cameras[c];
    CameraFrame frame = camera.first;
    cv::Mat mask;
    std::int64_t written = 0;
    try {
      for (bool have = true; !stop.load() && !failed.load() && Clock::now() < end;
           have = grab(c, &frame)) {
        if (!have) {
          if (camera.source->state() == CameraState::kStopped) break;  // a replay ran out
          continue;
        }
        if (camera.extractor && !camera.extractor->Extract(frame.image, &mask))
          mask = cv::Mat::zeros(frame.image.size(), CV_8UC1);
        // No lock: the writer takes each camera's frames on its own thread
        // (coding them in parallel), and only this thread writes camera c.
        writer.WriteFrame(c, frame.stamp, frame.image, options.write_masks ? mask : cv::Mat());
        if (options.frames > 0 && ++written >= options.frames) break;
      }
    } catch (const std::exception& e) {
      std::lock_guard lock(failure_mutex);
      failure = camera.config->name + ": " + e.what();
      failed.store(true);
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(cameras.size());
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) threads.emplace_back(record_camera, c);
  for (std::thread& thread : threads) thread.join();
  for (Camera& camera : cameras) camera.source->Stop();
  writer.Finish();
  if (failed.load())
    throw InputError(options.output_folder.string() + ": recording stopped: " + failure);
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  summary.bytes = writer.bytes_written();
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    summary.frames += writer.frames_written(c);
    const std::string backend_error = cameras[c].source->statistics().last_error;
    if (grab_failures[c] > 0) {
      summary.camera_errors.push_back(cameras[c].config->name + ": " +
                                      std::to_string(grab_failures[c]) +
                                      " frame(s) failed, the last: " + last_errors[c]);
    } else if (!backend_error.empty()) {
      summary.camera_errors.push_back(cameras[c].config->name + ": " + backend_error);
    }
  }
  return summary;
}

}  // namespace scanimate::acquisition
