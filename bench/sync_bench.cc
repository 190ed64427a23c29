// Frame-set assembly benchmark: an 8-camera, 25 fps rig of free-running
// cameras (clock offsets within +-3 s, drifts within +-100 ppm), host
// timestamps jittered by up to a quarter period, 1 % of frames dropped per
// camera, each camera seen 0..7 ms after its host timestamp. Assembled in
// host-timestamp mode and scored against the simulator's frame numbers.
// Prints figures and, as the last line, one JSON object. Never fails on time.
//
//   bench_sync [--quick] [--frames N] [--cameras N] [--jitter FRACTION]
//              [--drop P] [--seed S] [--device]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sync/evaluation.h"
#include "scanimate/sync/frame_sets.h"

namespace scanimate::sync {
namespace {

struct Arrival {
  FrameSetMember member;
  std::int64_t now = 0;
};

struct BenchOptions {
  std::int64_t frames = 100000;
  int cameras = 8;
  double jitter_fraction = 0.25;  // of a frame period
  double drop = 0.01;
  std::uint32_t seed = 7;
  bool device_mode = false;
};

int Run(const BenchOptions& o) {
  const std::int64_t frames = o.frames;
  const int cameras = o.cameras;
  const double fps = 25, jitter_fraction = o.jitter_fraction, drop = o.drop;
  const std::uint32_t seed = o.seed;
  const bool device_mode = o.device_mode;

  // Device mode: a shared clock (PTP), so no offsets or drifts.
  sim::FaultOptions faults =
      device_mode ? sim::FaultOptions{} : sim::FaultOptions::RandomClocks(cameras, 3.0, 100, seed);
  faults.seed = seed;
  faults.cameras.resize(cameras);
  faults.timestamp_jitter_s = jitter_fraction / fps;
  for (sim::CameraFaults& f : faults.cameras) f.drop_probability = drop;
  const sim::FaultModel model(faults, cameras, fps);

  std::vector<Arrival> arrivals;
  arrivals.reserve(static_cast<std::size_t>(frames * cameras));
  std::vector<std::vector<bool>> delivered(cameras, std::vector<bool>(frames, false));
  for (int c = 0; c < cameras; ++c) {
    for (std::int64_t k = 0; k < frames; ++k) {
      const sim::CameraFrameFate fate = model.Fate(c, k);
      if (!fate.delivered) continue;
      delivered[c][k] = true;
      Arrival a;
      a.member.camera = c;
      a.member.stamp = fate.stamp;
      a.member.payload_id = static_cast<std::uint64_t>(c * frames + k);
      a.now = fate.stamp.host_timestamp_ns + (c % 8) * 1'000'000;
      arrivals.push_back(a);
    }
  }
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.now < b.now; });

  SyncOptions options;
  options.mode =
      device_mode ? SyncOptions::Mode::kDeviceTimestamps : SyncOptions::Mode::kHostTimestamps;
  options.fps = fps;
  options.num_cameras = cameras;
  FrameSetAssembler assembler(options);
  std::vector<FrameSet> sets;
  sets.reserve(static_cast<std::size_t>(frames));
  const auto start = std::chrono::steady_clock::now();
  for (const Arrival& a : arrivals) {
    assembler.Push(a.member, a.now);
    for (FrameSet& set : assembler.Poll(a.now)) sets.push_back(std::move(set));
  }
  for (FrameSet& set : assembler.Flush()) sets.push_back(std::move(set));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const SyncScore score = ScoreFrameSets(sets, delivered);
  const SyncStatistics stats = assembler.statistics();
  std::printf("rig: %d cameras, %.0f fps, %lld frames (%.1f min), %s mode\n", cameras, fps,
              static_cast<long long>(frames), frames / fps / 60,
              device_mode ? "device-timestamp" : "host-timestamp");
  std::printf(
      "faults: jitter +-%.1f ms, drop %.2f %%, offsets within +-%.0f s, drift within "
      "+-%.0f ppm, seed %u\n",
      faults.timestamp_jitter_s * 1e3, drop * 100, device_mode ? 0.0 : 3.0,
      device_mode ? 0.0 : 100.0, seed);
  std::printf("assembly: %zu frames in %.3f s (%.2f us per frame)\n", arrivals.size(), seconds,
              seconds / std::max<std::size_t>(arrivals.size(), 1) * 1e6);
  std::printf(
      "sets: %lld emitted, %lld complete, %lld incomplete, %lld empty slots\n",
      static_cast<long long>(stats.sets_emitted), static_cast<long long>(stats.complete_sets),
      static_cast<long long>(stats.incomplete_sets), static_cast<long long>(stats.empty_slots));
  std::printf(
      "frames: %lld late, %lld duplicate, %lld off grid, %lld clock outliers\n",
      static_cast<long long>(stats.late_frames), static_cast<long long>(stats.duplicate_frames),
      static_cast<long long>(stats.off_grid_frames), static_cast<long long>(stats.clock_outliers));
  std::printf(
      "score: %lld of %lld complete rig frames correct (%.4f %%), %lld wrong, "
      "%lld of %lld incomplete sets flagged exactly, %lld frames unassigned\n",
      static_cast<long long>(score.correct_complete),
      static_cast<long long>(score.complete_rig_frames), score.correct_pct(),
      static_cast<long long>(score.wrong), static_cast<long long>(score.incomplete_flagged),
      static_cast<long long>(score.incomplete_sets), static_cast<long long>(score.unassigned));
  if (!device_mode) {
    double worst_drift = 0, worst_offset = 0;
    const double t = (frames - 1) / fps;
    for (int c = 0; c < cameras; ++c) {
      const ClockModel& clock = assembler.clock(c);
      const sim::CameraFaults& f = model.camera(c);
      worst_drift = std::max(worst_drift, std::abs(clock.drift_ppm() - f.clock_drift_ppm));
      const double offset =
          faults.transfer_latency_s - f.clock_offset_s - t * f.clock_drift_ppm * 1e-6;
      worst_offset = std::max(worst_offset, std::abs(clock.offset_s() - offset));
    }
    std::printf("clock models: worst drift error %.2f ppm, worst offset error %.3f ms\n",
                worst_drift, worst_offset * 1e3);
  }
  std::printf(
      "{\"sets\": %lld, \"correct_pct\": %.4f, \"wrong\": %lld, \"incomplete_flagged\": %lld}\n",
      static_cast<long long>(score.sets), score.correct_pct(), static_cast<long long>(score.wrong),
      static_cast<long long>(score.incomplete_flagged));
  return 0;
}

}  // namespace
}  // namespace scanimate::sync

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::sync::BenchOptions o;
  bool quick = false;
  CLI::App cli("Frame-set assembly benchmark: an 8-camera rig of free-running cameras",
               "bench_sync");
  cli.add_flag("--quick", quick, "5000 frames (the smoke test)");
  cli.add_option("--frames", o.frames, "Rig frames")->check(BoundedCount(1, 10000000));
  cli.add_option("--cameras", o.cameras, "Cameras")->check(BoundedCount(1, 64));
  cli.add_option("--jitter", o.jitter_fraction, "Host timestamp jitter, fraction of a period")
      ->check(FiniteNumber(0, 25));
  cli.add_option("--drop", o.drop, "Chance each camera frame is lost")->check(FiniteNumber(0, 1));
  cli.add_option("--seed", o.seed, "Seed of the clocks and faults")
      ->check(BoundedCount(0, 4294967295LL));
  cli.add_flag("--device", o.device_mode, "Device timestamps on a shared clock (PTP)");
  return ParseAndRun(cli, argc, argv, [&] {
    if (quick) o.frames = 5000;
    return scanimate::sync::Run(o);
  });
}
