#include "scanimate/sync/frame_sets.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "scanimate/core/error.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sync/evaluation.h"

namespace scanimate::sync {
namespace {

constexpr int kCameras = 8;
constexpr double kFps = 25;
constexpr std::int64_t kPeriodNs = 40'000'000;

struct Arrival {
  FrameSetMember member;
  std::int64_t now = 0;  // host time at which the assembler sees it
};

struct Stream {
  std::vector<Arrival> arrivals;             // in arrival order
  std::vector<std::vector<bool>> delivered;  // [camera][frame]
};

// Every camera's frames of rig frames [0, frames) as the fault model
// delivers them, seen by the assembler at their host timestamp plus a
// per-camera processing delay (camera c: c ms), in that order.
Stream BuildStream(const sim::FaultOptions& faults, std::int64_t frames) {
  const sim::FaultModel model(faults, kCameras, kFps);
  Stream stream;
  stream.delivered.assign(kCameras, std::vector<bool>(frames, false));
  for (int c = 0; c < kCameras; ++c) {
    for (std::int64_t k = 0; k < frames; ++k) {
      const sim::CameraFrameFate fate = model.Fate(c, k);
      if (!fate.delivered) continue;
      stream.delivered[c][k] = true;
      Arrival a;
      a.member.camera = c;
      a.member.stamp = fate.stamp;
      a.member.payload_id = static_cast<std::uint64_t>(c * frames + k);
      a.now = fate.stamp.host_timestamp_ns + c * 1'000'000;
      stream.arrivals.push_back(a);
    }
  }
  std::stable_sort(stream.arrivals.begin(), stream.arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.now < b.now; });
  return stream;
}

struct Emitted {
  std::vector<FrameSet> sets;
  std::vector<std::int64_t> emitted_at;  // Poll time of each set (Flush: -1)
};

Emitted Feed(FrameSetAssembler& assembler, const std::vector<Arrival>& arrivals) {
  Emitted out;
  for (const Arrival& a : arrivals) {
    assembler.Push(a.member, a.now);
    for (FrameSet& set : assembler.Poll(a.now)) {
      out.sets.push_back(std::move(set));
      out.emitted_at.push_back(a.now);
    }
  }
  for (FrameSet& set : assembler.Flush()) {
    out.sets.push_back(std::move(set));
    out.emitted_at.push_back(-1);
  }
  return out;
}

SyncOptions Options(SyncOptions::Mode mode) {
  SyncOptions options;
  options.mode = mode;
  options.fps = kFps;
  options.num_cameras = kCameras;
  return options;
}

// Rig frames some (not all) cameras delivered.
std::int64_t PartialRigFrames(const Stream& stream) {
  std::int64_t partial = 0;
  for (std::size_t k = 0; k < stream.delivered[0].size(); ++k) {
    int n = 0;
    for (int c = 0; c < kCameras; ++c) n += stream.delivered[c][k];
    partial += n > 0 && n < kCameras;
  }
  return partial;
}

// Sets are in strictly increasing sequence order, each member sits at its
// camera's index, no frame is in two sets, and each camera's frames follow
// its own order.
void ExpectWellFormed(const std::vector<FrameSet>& sets) {
  std::set<std::uint64_t> payloads;
  std::vector<std::int64_t> last_frame(kCameras, -1);
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const FrameSet& set = sets[i];
    if (i > 0) {
      ASSERT_GT(set.sequence, sets[i - 1].sequence);
      ASSERT_GT(set.nominal_host_ns, sets[i - 1].nominal_host_ns);
    }
    ASSERT_EQ(set.members.size(), static_cast<std::size_t>(kCameras));
    std::vector<int> missing;
    for (int c = 0; c < kCameras; ++c) {
      if (!set.members[c]) {
        missing.push_back(c);
        continue;
      }
      ASSERT_EQ(set.members[c]->camera, c);
      ASSERT_TRUE(payloads.insert(set.members[c]->payload_id).second) << "frame in two sets";
      ASSERT_GT(set.members[c]->stamp.frame_index, last_frame[c]);
      last_frame[c] = set.members[c]->stamp.frame_index;
    }
    ASSERT_EQ(set.missing, missing);
    ASSERT_EQ(set.complete, missing.empty());
  }
}

TEST(FrameSetAssemblerTest, PerfectClocksGiveEverySetCorrectly) {
  for (auto mode : {SyncOptions::Mode::kHostTimestamps, SyncOptions::Mode::kDeviceTimestamps}) {
    const Stream stream = BuildStream(sim::FaultOptions{}, 1000);
    FrameSetAssembler assembler(Options(mode));
    const Emitted emitted = Feed(assembler, stream.arrivals);
    const SyncScore score = ScoreFrameSets(emitted.sets, stream.delivered);
    EXPECT_EQ(score.sets, 1000);
    EXPECT_EQ(score.correct_complete, 1000);
    EXPECT_EQ(score.wrong, 0);
    EXPECT_EQ(score.incomplete_sets, 0);
    EXPECT_EQ(score.unassigned, 0);
    ExpectWellFormed(emitted.sets);
    EXPECT_EQ(emitted.sets.front().sequence, 0);
    EXPECT_EQ(emitted.sets.back().sequence, 999);
    // Complete sets are emitted when their last frame arrives, not at the deadline.
    for (std::size_t i = 0; i < emitted.sets.size(); ++i) {
      if (emitted.emitted_at[i] < 0) continue;
      EXPECT_LT(emitted.emitted_at[i], emitted.sets[i].nominal_host_ns + kPeriodNs / 2);
    }
  }
}

sim::FaultOptions HardFaults(std::uint32_t seed) {
  sim::FaultOptions faults = sim::FaultOptions::RandomClocks(kCameras, 3.0, 100, seed);
  faults.timestamp_jitter_s = 0.25 / kFps;  // a quarter of the period
  for (sim::CameraFaults& f : faults.cameras) f.drop_probability = 0.01;
  return faults;
}

TEST(FrameSetAssemblerTest, HostModeSurvivesJitterDropsOffsetsAndDrift) {
  for (std::uint32_t seed : {3u, 17u, 42u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const sim::FaultOptions faults = HardFaults(seed);
    const Stream stream = BuildStream(faults, 3000);
    FrameSetAssembler assembler(Options(SyncOptions::Mode::kHostTimestamps));
    const Emitted emitted = Feed(assembler, stream.arrivals);
    const SyncScore score = ScoreFrameSets(emitted.sets, stream.delivered);
    ExpectWellFormed(emitted.sets);
    EXPECT_GT(score.complete_rig_frames, 2500);
    EXPECT_GE(score.correct_pct(), 99.9);
    EXPECT_EQ(score.wrong, 0);
    EXPECT_EQ(score.unassigned, 0);
    // Every incomplete set flagged with exactly the cameras that dropped its frame.
    EXPECT_EQ(score.incomplete_sets, PartialRigFrames(stream));
    EXPECT_EQ(score.incomplete_flagged, score.incomplete_sets);
    const SyncStatistics stats = assembler.statistics();
    EXPECT_EQ(stats.late_frames, 0);
    EXPECT_EQ(stats.duplicate_frames, 0);
    EXPECT_EQ(stats.off_grid_frames, 0);
    EXPECT_EQ(stats.frames_assigned, static_cast<std::int64_t>(stream.arrivals.size()));
    // The clock models found each camera's drift and offset.
    for (int c = 0; c < kCameras; ++c) {
      const ClockModel& clock = assembler.clock(c);
      EXPECT_TRUE(clock.converged());
      EXPECT_NEAR(clock.drift_ppm(), faults.cameras[c].clock_drift_ppm, 15) << c;
      const double t = 2999 / kFps;  // about the newest pair
      EXPECT_NEAR(clock.offset_s(),
                  faults.transfer_latency_s - faults.cameras[c].clock_offset_s -
                      t * faults.cameras[c].clock_drift_ppm * 1e-6,
                  2e-3)
          << c;
    }
  }
}

TEST(FrameSetAssemblerTest, DeviceModeFlagsADisconnectedCameraAtTheDeadline) {
  sim::FaultOptions faults;  // a shared clock: no offsets, no drift
  faults.timestamp_jitter_s = 0.25 / kFps;
  faults.cameras.resize(kCameras);
  faults.cameras[3].disconnect_from_frame = 500;
  faults.cameras[3].reconnect_at_frame = 700;
  const Stream stream = BuildStream(faults, 1500);
  SyncOptions options = Options(SyncOptions::Mode::kDeviceTimestamps);
  FrameSetAssembler assembler(options);
  const Emitted emitted = Feed(assembler, stream.arrivals);
  ExpectWellFormed(emitted.sets);
  const SyncScore score = ScoreFrameSets(emitted.sets, stream.delivered);
  EXPECT_EQ(score.sets, 1500);
  EXPECT_EQ(score.correct_complete, 1300);
  EXPECT_EQ(score.wrong, 0);
  EXPECT_EQ(score.incomplete_sets, 200);
  EXPECT_EQ(score.incomplete_flagged, 200);
  const std::int64_t deadline = 2 * kPeriodNs;
  for (std::size_t i = 0; i < emitted.sets.size(); ++i) {
    const FrameSet& set = emitted.sets[i];
    const std::int64_t k = set.members[0]->stamp.frame_index;
    // The nominal host time is the exposure plus the mean latency (once the
    // shared clock model has a few seconds of pairs, to within 1 ms).
    EXPECT_NEAR(static_cast<double>(set.nominal_host_ns), k * kPeriodNs + 4e6, k < 100 ? 3e6 : 1e6);
    if (set.complete) continue;
    EXPECT_EQ(set.missing, std::vector<int>{3});
    EXPECT_GE(k, 500);
    EXPECT_LT(k, 700);
    // Emitted at the first poll after its deadline, not before.
    ASSERT_GE(emitted.emitted_at[i], set.nominal_host_ns + deadline);
    EXPECT_LT(emitted.emitted_at[i], set.nominal_host_ns + deadline + kPeriodNs / 2);
  }
}

TEST(FrameSetAssemblerTest, NeverTwoFramesOfOneCameraInASet) {
  // Jitter well beyond a quarter period, frames pushed twice, a camera whose
  // host stamps run 15 ms late: the structure holds whatever the timing.
  sim::FaultOptions free_running = HardFaults(5);
  free_running.timestamp_jitter_s = 0.4 / kFps;
  sim::FaultOptions shared_clock;
  shared_clock.timestamp_jitter_s = 0.4 / kFps;
  shared_clock.cameras.resize(kCameras);
  for (sim::CameraFaults& f : shared_clock.cameras) f.drop_probability = 0.02;
  for (auto mode : {SyncOptions::Mode::kHostTimestamps, SyncOptions::Mode::kDeviceTimestamps}) {
    const bool host = mode == SyncOptions::Mode::kHostTimestamps;
    SCOPED_TRACE(host ? "host" : "device");
    const Stream stream = BuildStream(host ? free_running : shared_clock, 2000);
    std::vector<Arrival> arrivals;
    for (std::size_t i = 0; i < stream.arrivals.size(); ++i) {
      Arrival a = stream.arrivals[i];
      if (a.member.camera == 6) a.member.stamp.host_timestamp_ns += 15'000'000;
      arrivals.push_back(a);
      if (i % 37 == 0) arrivals.push_back(a);  // the same frame again
    }
    FrameSetAssembler assembler(Options(mode));
    const Emitted emitted = Feed(assembler, arrivals);
    ExpectWellFormed(emitted.sets);
    const SyncStatistics stats = assembler.statistics();
    EXPECT_GT(stats.duplicate_frames, 0);
    EXPECT_EQ(stats.frames_pushed, static_cast<std::int64_t>(arrivals.size()));
    EXPECT_EQ(stats.frames_pushed, stats.frames_assigned + stats.duplicate_frames +
                                       stats.late_frames + stats.off_grid_frames);
  }
}

TEST(FrameSetAssemblerTest, HostModeLearnsACamerasExtraLatency) {
  // Camera 6's frames reach the host 14 ms later than the others' (beyond
  // the 10 ms tolerance): its lag is learned and its frames still meet.
  sim::FaultOptions faults = HardFaults(8);
  faults.timestamp_jitter_s = 0.002;
  Stream stream = BuildStream(faults, 2000);
  for (Arrival& a : stream.arrivals) {
    if (a.member.camera == 6) {
      a.member.stamp.host_timestamp_ns += 14'000'000;
      a.now += 14'000'000;
    }
  }
  std::stable_sort(stream.arrivals.begin(), stream.arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.now < b.now; });
  FrameSetAssembler assembler(Options(SyncOptions::Mode::kHostTimestamps));
  const Emitted emitted = Feed(assembler, stream.arrivals);
  ExpectWellFormed(emitted.sets);
  const SyncScore score = ScoreFrameSets(emitted.sets, stream.delivered);
  EXPECT_EQ(score.wrong, 0);
  EXPECT_GE(score.correct_pct(), 99.9);
  EXPECT_LE(assembler.statistics().off_grid_frames, 10);
}

TEST(FrameSetAssemblerTest, OptionsAreValidated) {
  std::string why;
  EXPECT_TRUE(SyncOptions{}.IsValid(&why));
  auto expect_invalid = [](SyncOptions options, const std::string& key) {
    std::string why;
    EXPECT_FALSE(options.IsValid(&why)) << key;
    EXPECT_NE(why.find(key), std::string::npos) << why;
    EXPECT_THROW(FrameSetAssembler{options}, InputError) << key;
  };
  SyncOptions options;
  options.fps = 0;
  expect_invalid(options, "fps");
  options = {};
  options.num_cameras = 0;
  expect_invalid(options, "num_cameras");
  options = {};
  options.tolerance_fraction = 0.5;
  expect_invalid(options, "tolerance_fraction");
  options = {};
  options.deadline_periods = 0;
  expect_invalid(options, "deadline_periods");
  options = {};
  options.phase_gain = 0;
  expect_invalid(options, "phase_gain");
  options = {};
  options.clock.min_samples = 0;
  expect_invalid(options, "min_samples");

  FrameSetAssembler assembler(Options(SyncOptions::Mode::kHostTimestamps));
  FrameSetMember bad;
  bad.camera = kCameras;
  EXPECT_THROW(assembler.Push(bad, 0), InputError);
  bad.camera = -1;
  EXPECT_THROW(assembler.Push(bad, 0), InputError);
  EXPECT_THROW(assembler.clock(kCameras), InputError);
}

TEST(FrameSetAssemblerTest, LateDuplicateAndOffGridFramesAreCountedAndDropped) {
  const Stream stream = BuildStream(sim::FaultOptions{}, 300);
  FrameSetAssembler assembler(Options(SyncOptions::Mode::kDeviceTimestamps));
  std::vector<FrameSet> sets;
  auto poll = [&](std::int64_t now) {
    for (FrameSet& set : assembler.Poll(now)) sets.push_back(std::move(set));
  };
  for (const Arrival& a : stream.arrivals) {
    assembler.Push(a.member, a.now);
    if (a.member.stamp.frame_index == 100 && a.member.camera == 2) {
      assembler.Push(a.member, a.now);  // duplicate
      Arrival off = a;
      off.member.stamp.device_timestamp_ns += kPeriodNs / 2;  // between two slots
      assembler.Push(off.member, a.now);
    }
    poll(a.now);
  }
  // Frame 10 of camera 5 again, long after its set went out.
  const Arrival old = stream.arrivals[10 * kCameras + 5];
  ASSERT_EQ(old.member.stamp.frame_index, 10);
  assembler.Push(old.member, stream.arrivals.back().now);
  poll(stream.arrivals.back().now);
  for (FrameSet& set : assembler.Flush()) sets.push_back(std::move(set));
  const SyncStatistics stats = assembler.statistics();
  EXPECT_EQ(stats.duplicate_frames, 1);
  EXPECT_EQ(stats.late_frames, 1);
  EXPECT_EQ(stats.off_grid_frames, 1);
  const SyncScore score = ScoreFrameSets(sets, stream.delivered);
  EXPECT_EQ(score.correct_complete, 300);
  EXPECT_EQ(score.wrong, 0);
  ExpectWellFormed(sets);
}

TEST(FrameSetAssemblerTest, FlushEmitsWhatIsOpenAndSkipsEmptySlots) {
  const Stream stream = BuildStream(sim::FaultOptions{}, 100);
  FrameSetAssembler assembler(Options(SyncOptions::Mode::kHostTimestamps));
  std::vector<FrameSet> sets;
  for (const Arrival& a : stream.arrivals) {
    // Rig frames 40..49 never arrive from any camera (a host stall).
    if (a.member.stamp.frame_index >= 40 && a.member.stamp.frame_index < 50) continue;
    if (a.member.stamp.frame_index == 99 && a.member.camera == 7) continue;  // last set short
    assembler.Push(a.member, a.now);
    for (FrameSet& set : assembler.Poll(a.now)) sets.push_back(std::move(set));
  }
  const std::vector<FrameSet> rest = assembler.Flush();
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].sequence, 99);
  EXPECT_EQ(rest[0].missing, std::vector<int>{7});
  sets.insert(sets.end(), rest.begin(), rest.end());
  EXPECT_EQ(sets.size(), 90u);
  EXPECT_EQ(assembler.statistics().empty_slots, 10);
  for (const FrameSet& set : sets) EXPECT_EQ(set.sequence, set.members[0]->stamp.frame_index);
  ExpectWellFormed(sets);
}

}  // namespace
}  // namespace scanimate::sync
