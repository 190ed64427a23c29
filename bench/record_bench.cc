// Recorder benchmark (issue 10): the recorder (acquisition::Record) writes a
// session while its cameras stream. The cameras are a bench:// backend that
// delivers frames the simulated studio rendered beforehand, on its own clock
// at the rig's rate, into 8 buffers per camera like a real driver: a frame
// that finds them full is dropped. Measured: frames written, frames dropped,
// MB/s written, the process's CPU (JSON "cores": CPU seconds per written
// frame x the rig's frames per second, what keeping up takes; the printed
// line also gives CPU seconds / wall seconds) and bytes per stored frame. Then the replay cost: the
// 8 x 640x480 session's frames and masks decoded in a process of its own (cores at 25 fps). Before
// that, the session format's codec against PNG level 1 on the same frames. Prints figures and, as
// the last line, one JSON object. Never fails on time.
//
//   bench_record [--quick] [--seconds S] [--work DIR]
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "bench_cli.h"
#include "scanimate/acquisition/camera.h"
#include "scanimate/acquisition/camera_backend.h"
#include "scanimate/acquisition/recorder.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/session.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/people.h"
#include "scanimate/sim/studio.h"

namespace scanimate::acquisition {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double CpuSeconds(int who = RUSAGE_SELF) {
  rusage usage{};
  getrusage(who, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// The frames one case streams: a few rendered frame sets, cycled.
struct FramePool {
  PixelFormat format = PixelFormat::kBgr8;
  std::vector<std::vector<cv::Mat>> frames;  // [camera][k]
  std::vector<cv::Mat> plates;               // [camera]
};

FramePool Render(int cameras, int width, int height, bool bayer, int sets) {
  sim::PersonOptions person;
  person.target_triangles = 20000;
  const sim::Person performer = sim::GeneratePerson(person);
  sim::WalkOptions walk;
  walk.shape = performer.shape;
  sim::SimulationOptions options;
  options.rig.num_cameras = cameras;
  options.rig.width = width;
  options.rig.height = height;
  options.studio.bayer = bayer;
  sim::StudioSimulation simulation(performer, sim::GenerateWalk(walk), options);
  FramePool pool;
  pool.format = bayer ? PixelFormat::kBayerBggr8 : PixelFormat::kBgr8;
  pool.plates = simulation.RenderBackgrounds();
  pool.frames.resize(cameras);
  sim::SimulatedFrameSet set;
  for (int k = 0; k < sets; ++k) {
    simulation.RenderFrameSet(std::min<std::int64_t>(k * 5, simulation.num_frames() - 1), &set);
    for (int c = 0; c < cameras; ++c) pool.frames[c].push_back(set.cameras[c].image.clone());
  }
  return pool;
}

// The bench:// camera: frames of the pool on its own clock, 8 buffers.
class BenchCamera : public ReportingCameraSource {
 public:
  BenchCamera(const FramePool* pool, int camera, double fps)
      : pool_(pool), camera_(camera), fps_(fps) {}
  ~BenchCamera() override { Stop(); }
  std::string uri() const override { return "bench://" + std::to_string(camera_); }
  SettingsResult Configure(const CameraSettings& settings) override {
    return ValidateSettings(settings);
  }
  void Start() override {
    running_ = true;
    SetState(CameraState::kStreaming);
    thread_ = std::thread([this] { Stream(); });
  }
  void Stop() override {
    running_ = false;
    ready_.notify_all();
    if (thread_.joinable()) thread_.join();
    SetState(CameraState::kStopped);
  }
  GrabResult Grab(CameraFrame* frame, std::chrono::milliseconds timeout) override {
    std::unique_lock lock(queue_mutex_);
    if (!ready_.wait_for(lock, timeout, [this] { return !queue_.empty() || !running_; }))
      return GrabResult::kTimeout;
    if (queue_.empty()) return GrabResult::kEnded;
    *frame = std::move(queue_.front());
    queue_.pop_front();
    return GrabResult::kFrame;
  }
  std::int64_t dropped() const { return dropped_.load(); }

 private:
  void Stream() {
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps_));
    auto next = Clock::now();
    for (std::int64_t k = 0; running_; ++k) {
      std::this_thread::sleep_until(next);
      next += period;
      CameraFrame frame;
      frame.camera = camera_;
      frame.format = pool_->format;
      const auto& frames = pool_->frames[camera_];
      frame.image = frames[k % frames.size()];  // shared, not copied: a driver's buffer
      frame.stamp =
          FrameStamp{k, k * 1'000'000'000LL / static_cast<std::int64_t>(fps_), HostNowNs()};
      std::lock_guard lock(queue_mutex_);
      if (queue_.size() >= kBuffers) {
        ++dropped_;
        continue;
      }
      queue_.push_back(std::move(frame));
      ready_.notify_one();
    }
  }
  static constexpr std::size_t kBuffers = 8;
  const FramePool* pool_;
  int camera_;
  double fps_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::mutex queue_mutex_;
  std::condition_variable ready_;
  std::deque<CameraFrame> queue_;
  std::atomic<std::int64_t> dropped_{0};
};

// The cameras the backend opened, by rig index, for their drop counts.
const FramePool* g_pool = nullptr;
double g_fps = 25;
std::map<int, BenchCamera*> g_cameras;
std::mutex g_cameras_mutex;

struct CaseResult {
  std::string name;
  std::int64_t frames = 0, dropped = 0;
  double mb_per_s = 0, cores = 0, bytes_per_frame = 0;
};

CaseResult RecordCase(const std::string& name, const FramePool& pool, double fps, bool masks,
                      double seconds, const fs::path& work) {
  const int cameras = static_cast<int>(pool.frames.size());
  g_pool = &pool;
  g_fps = fps;
  g_cameras.clear();
  AcquireConfig config;
  config.source = "bench";
  config.host = "bench";
  for (int c = 0; c < cameras; ++c) {
    AcquireCameraConfig camera;
    camera.name = "cam" + std::to_string(c);
    camera.uri = "bench://" + std::to_string(c);
    camera.rig_index = c;
    if (masks) {
      camera.background = work / (name + "-plate" + std::to_string(c) + ".png");
      WriteImageFile(camera.background, pool.plates[c]);
    }
    config.cameras.push_back(camera);
  }
  RecordOptions options;
  options.output_folder = work / name;
  fs::remove_all(options.output_folder);
  options.duration_s = seconds;
  options.write_masks = masks;
  options.check_disk = false;
  options.assumed_fps = fps;
  std::atomic<bool> stop{false};
  const double cpu_start = CpuSeconds();
  const auto start = Clock::now();
  const RecordSummary summary = Record(config, options, stop);
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const double cpu = CpuSeconds() - cpu_start;
  CaseResult result;
  result.name = name;
  result.frames = summary.frames;
  {
    std::lock_guard lock(g_cameras_mutex);
    for (const auto& [index, camera] : g_cameras) result.dropped += camera->dropped();
  }
  result.mb_per_s = summary.mb_per_s();
  // The cores the recorder needs to keep up: its CPU per written frame times
  // the rig's frames per second. Equal to cpu / wall when nothing dropped;
  // on a starved machine (drops) cpu / wall is only the share it got.
  const double cpu_per_frame = summary.frames > 0 ? cpu / summary.frames : 0;
  result.cores = cpu_per_frame * fps * cameras;
  result.bytes_per_frame = summary.frames > 0 ? double(summary.bytes) / summary.frames : 0;
  std::printf(
      "  %-28s %7lld frames, %5lld dropped, %6.1f MB/s, %.2f cores used (%.2f ms CPU per frame: "
      "%.2f cores at the rig's rate), %8.0f bytes/frame (%.1f%% of raw)\n",
      name.c_str(), static_cast<long long>(result.frames), static_cast<long long>(result.dropped),
      result.mb_per_s, cpu / wall, 1e3 * cpu_per_frame, result.cores, result.bytes_per_frame,
      100.0 * result.bytes_per_frame / (pool.frames[0][0].total() * pool.frames[0][0].elemSize()));
  std::fflush(stdout);
  return result;
}

// The session format's codec against PNG level 1 on the pool's frames.
void CompareWithPng(const FramePool& pool, const std::string& label) {
  double png_bytes = 0, png_s = 0, png_decode_s = 0, store_bytes = 0, store_s = 0;
  int n = 0;
  std::vector<std::uint8_t> png;
  for (const auto& camera : pool.frames) {
    for (const cv::Mat& frame : camera) {
      auto t = Clock::now();
      png = EncodePng(frame, 1);
      png_s += std::chrono::duration<double>(Clock::now() - t).count();
      png_bytes += png.size();
      t = Clock::now();
      DecodeImageBytes(png, frame.channels() == 3 ? ImageColour::kBgr : ImageColour::kGrey);
      png_decode_s += std::chrono::duration<double>(Clock::now() - t).count();
      t = Clock::now();
      store_bytes += StoredFrameBytes(frame, pool.format);
      store_s += std::chrono::duration<double>(Clock::now() - t).count();
      ++n;
    }
  }
  const double raw = pool.frames[0][0].total() * pool.frames[0][0].elemSize();
  std::printf(
      "  %s: PNG level 1 %.3f of raw, %.2f ms to encode, %.2f ms to decode; session format 2 "
      "%.3f of raw, %.2f ms to encode\n",
      label.c_str(), png_bytes / n / raw, 1e3 * png_s / n, 1e3 * png_decode_s / n,
      store_bytes / n / raw, 1e3 * store_s / n);
}

// Replay: every frame and mask of the session decoded on one thread; its
// cores are what decoding costs at `fps` on every camera.
CaseResult ReplayCase(const fs::path& folder, double fps) {
  const SessionReader session(folder);
  std::int64_t frames = 0;
  const double cpu_start = CpuSeconds();
  const double thread_start = CpuSeconds(RUSAGE_THREAD);
  for (int c = 0; c < session.num_cameras(); ++c) {
    for (std::size_t k = 0; k < session.frames(c).size(); ++k) {
      session.ReadFrame(c, k);
      if (session.info().has_masks) session.ReadMask(c, k);
      ++frames;
    }
  }
  const double process_cpu = CpuSeconds() - cpu_start;
  const double cpu = CpuSeconds(RUSAGE_THREAD) - thread_start;
  std::printf("  replay CPU: %.2f s on the decoding thread, %.2f s for the whole process\n", cpu,
              process_cpu);
  // The process's CPU counts (a library's idle threads spinning too: the
  // thread's own CPU is printed beside it).
  const double per_frame = frames > 0 ? process_cpu / frames : 0;
  const double cores = per_frame * fps * session.num_cameras();
  std::printf(
      "  replay: %lld frames+masks decoded, %.3f ms each: %.3f cores for %d x %dx%d at %g fps\n",
      static_cast<long long>(frames), 1e3 * per_frame, cores, session.num_cameras(),
      session.info().width, session.info().height, fps);
  std::uint64_t bytes = 0;
  for (int c = 0; c < session.num_cameras(); ++c) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(folder / session.info().cameras[c], ec))
      bytes += entry.is_regular_file() ? entry.file_size() : 0;
  }
  CaseResult result;
  result.name = "replay_" + folder.filename().string();
  result.frames = frames;
  result.mb_per_s = process_cpu > 0 ? bytes / 1e6 / process_cpu : 0;  // decoded per CPU second
  result.cores = cores;
  result.bytes_per_frame = frames > 0 ? double(bytes) / frames : 0;
  return result;
}

struct BenchOptions {
  bool quick = false;
  double seconds = 60;
  std::string work;
  std::string replay_only;  // the replay case alone, in this process (see ReplayInOwnProcess)
};

// The replay case in a process of its own, as an acquire daemon's replay
// is: this program run again with --replay-only FOLDER, once the sessions
// are on disk (sync). Right after the recordings it measures about 1.0 ms a
// frame; the same program on a session read later, on a settled machine,
// 0.57-0.62 ms (docs/sessions.md: not explained yet).
// The replay is at 25 fps, the 640x480 case's rate.
CaseResult ReplayInOwnProcess(const fs::path& folder) {
  auto quote = [](const std::string& text) {
    std::string quoted = "'";
    for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return quoted + "'";
  };
  std::fflush(stdout);
  ::sync();
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  FILE* child =
      ::popen((quote(self) + " --replay-only " + quote(folder.string()) + " 2>&1").c_str(), "r");
  if (!child) throw std::runtime_error("cannot run the replay process");
  CaseResult result;
  result.name = "replay_" + folder.filename().string();
  char line[512];
  while (std::fgets(line, sizeof line, child)) {
    long long frames = 0;
    double cores = 0, mb_per_s = 0, bytes = 0;
    if (std::sscanf(line, "replay-result %lld %lf %lf %lf", &frames, &cores, &mb_per_s, &bytes) ==
        4) {
      result.frames = frames;
      result.cores = cores;
      result.mb_per_s = mb_per_s;
      result.bytes_per_frame = bytes;
    } else {
      std::fputs(line, stdout);
    }
  }
  if (::pclose(child) != 0 || result.frames == 0)
    throw std::runtime_error("the replay process failed (see above)");
  return result;
}

int Run(const BenchOptions& o) {
  if (!o.replay_only.empty()) {
    const CaseResult r = ReplayCase(o.replay_only, 25);
    std::printf("replay-result %lld %.6f %.6f %.1f\n", static_cast<long long>(r.frames), r.cores,
                r.mb_per_s, r.bytes_per_frame);
    return 0;
  }
  const double seconds = o.quick ? 2 : o.seconds;
  fs::path work = o.work.empty()
                      ? fs::temp_directory_path() / ("bench_record_" + std::to_string(getpid()))
                      : fs::path(o.work);
  CheckOutputLocation(work, "--work");
  fs::create_directories(work);
  RegisterCameraBackend(CameraBackend{
      "bench",
      [](const CameraUri& uri, int index) -> std::unique_ptr<CameraSource> {
        auto camera = std::make_unique<BenchCamera>(g_pool, std::stoi(uri.target), g_fps);
        std::lock_guard lock(g_cameras_mutex);
        g_cameras[index] = camera.get();
        return camera;
      },
      {}});
  const int sets = o.quick ? 2 : 6;
  const int large_w = o.quick ? 640 : 1280, large_h = o.quick ? 512 : 1024;
  std::printf("rendering the frames (%d frame sets per case)...\n", sets);
  std::fflush(stdout);
  const FramePool vga = Render(8, 640, 480, false, sets);
  const FramePool large = Render(8, large_w, large_h, true, sets);
  FramePool large4 = large;
  large4.frames.resize(4);
  large4.plates.resize(4);
  std::printf("codec, on the rendered frames:\n");
  CompareWithPng(vga, "8 x 640x480 colour");
  CompareWithPng(large,
                 "8 x " + std::to_string(large_w) + "x" + std::to_string(large_h) + " Bayer");
  std::printf("recording %.0f s per case:\n", seconds);
  std::vector<CaseResult> results;
  results.push_back(RecordCase("8x640x480_bgr_25fps_masks", vga, 25, true, seconds, work));
  results.push_back(
      RecordCase("4x" + std::to_string(large_w) + "x" + std::to_string(large_h) + "_bayer_30fps",
                 large4, 30, false, seconds, work));
  results.push_back(
      RecordCase("8x" + std::to_string(large_w) + "x" + std::to_string(large_h) + "_bayer_30fps",
                 large, 30, false, seconds, work));
  results.push_back(ReplayInOwnProcess(work / results[0].name));
  if (o.work.empty()) fs::remove_all(work);

  auto list = [&](auto field, const char* format) {
    std::string out;
    for (const CaseResult& r : results) {
      char text[64];
      std::snprintf(text, sizeof text, format, field(r));
      out += (out.empty() ? "" : ", ") + std::string(text);
    }
    return out;
  };
  std::string cases;
  for (const CaseResult& r : results) cases += (cases.empty() ? "\"" : ", \"") + r.name + "\"";
  std::printf(
      "{\"cases\": [%s], \"frames\": [%s], \"dropped\": [%s], \"mb_per_s\": [%s], \"cores\": [%s], "
      "\"bytes_per_frame\": [%s]}\n",
      cases.c_str(),
      list([](const CaseResult& r) { return static_cast<long long>(r.frames); }, "%lld").c_str(),
      list([](const CaseResult& r) { return static_cast<long long>(r.dropped); }, "%lld").c_str(),
      list([](const CaseResult& r) { return r.mb_per_s; }, "%.1f").c_str(),
      list([](const CaseResult& r) { return r.cores; }, "%.3f").c_str(),
      list([](const CaseResult& r) { return r.bytes_per_frame; }, "%.0f").c_str());
  return 0;
}

}  // namespace
}  // namespace scanimate::acquisition

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::acquisition::BenchOptions o;
  CLI::App cli("The recorder writing a session while its cameras stream (issue 10)",
               "bench_record");
  cli.add_flag("--quick", o.quick, "2 s per case at smaller sizes (smoke test)");
  cli.add_option("--seconds", o.seconds, "Recording time per case")
      ->capture_default_str()
      ->check(FiniteNumber(0.5, 3600));
  cli.add_option("--work", o.work, "Folder for the sessions (kept; default: a temporary one)");
  cli.add_option("--replay-only", o.replay_only,
                 "Only decode this session's frames and masks (the replay case's own process)");
  return ParseAndRun(cli, argc, argv, [&] { return scanimate::acquisition::Run(o); });
}
