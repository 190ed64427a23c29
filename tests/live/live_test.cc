// `scanimate live` as an operator runs it: a small simulated session played
// through the real daemons (two acquire daemons, the tracker, the retarget
// daemon), each its own process, over loopback ZeroMQ; then its outputs,
// its crash test and its refusals.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/image_codec.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/bvh.h"
#include "testing/run_program.h"
#include "testing/temp_folder.h"

namespace scanimate::live {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;
using ::testing::HasSubstr;

constexpr int kCameras = 4;
constexpr int kFrames = 50;  // 2 s at 25 fps

using test_support::Quote;
using test_support::RunResult;

RunResult RunScanimate(const std::string& arguments) {
  return test_support::RunCommand(std::string(SCANIMATE_EXE) + " " + arguments);
}

// Ports below the ephemeral range (where the other tests' free ports come
// from), 100 apart per process: a run takes 22 from its base, and the tests
// of one process start at +0, +25, +50 and +75.
int PortBase() { return 20000 + 100 * (getpid() % 120); }

// What every test here starts from, made once per binary: a 2 s session of
// a generated performer (4 cameras, 160x120, ground truth), its shape
// tracked on the first frames, and a generated scan of someone else with
// markers from the tracked template.
struct Studio {
  fs::path root, session, tracked, scan;
};

const Studio& Prepared() {
  static const Studio studio = [] {
    Studio s;
    s.root = fs::temp_directory_path() / ("scanimate_live_" + std::to_string(getpid()));
    fs::remove_all(s.root);
    fs::create_directories(s.root);
    s.session = s.root / "session";
    s.tracked = s.root / "tracked";
    s.scan = s.root / "scan";
    sim::PersonOptions person;
    person.target_triangles = 20000;
    sim::WalkOptions walk;
    walk.duration_s = 2;
    sim::SimulationOptions options;
    options.rig.num_cameras = kCameras;
    options.rig.width = 160;
    options.rig.height = 120;
    options.num_frames = kFrames;
    sim::StudioSimulation simulation(sim::GeneratePerson(person), sim::GenerateWalk(walk), options);
    sim::WriteSimulatedSession(simulation, s.session);
    const RunResult track = RunScanimate("track " + Quote(s.session) + " --out " +
                                         Quote(s.tracked) + " --frames 10 --quiet");
    EXPECT_EQ(track.exit_code, 0) << track.output;
    const RunResult scan =
        RunScanimate("scan --out " + Quote(s.scan) +
                     " --performer tall_slim --triangles 20000 --template " + Quote(s.tracked));
    EXPECT_EQ(scan.exit_code, 0) << scan.output;
    return s;
  }();
  return studio;
}

struct Cleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(fs::temp_directory_path() / ("scanimate_live_" + std::to_string(getpid())),
                   ignored);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);

std::string LiveArguments(const Studio& s, const fs::path& out, int port_base) {
  return "live " + Quote(s.session) + " --tracked " + Quote(s.tracked) + " --scan " +
         Quote(s.scan / "scan.ply") + " --out " + Quote(out) + " --port-base " +
         std::to_string(port_base);
}

// `scanimate track` over the whole session with the prepared shape: its
// mean joint error against the ground truth (mm), from its log line.
double OfflineJointErrorMm(const Studio& s, const fs::path& out) {
  const RunResult track = RunScanimate("track " + Quote(s.session) + " --shape " +
                                       Quote(s.tracked / "shape.json") + " --out " + Quote(out));
  EXPECT_EQ(track.exit_code, 0) << track.output;
  const std::string marker = "joint error against the ground truth: mean ";
  const std::size_t at = track.output.find(marker);
  if (at == std::string::npos) {
    ADD_FAILURE() << "no joint error in: " << track.output;
    return 0.0;
  }
  return std::stod(track.output.substr(at + marker.size()));
}

nlohmann::json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

bool HaveOpenGl() {
  std::string why;
  return sim::HeadlessOpenGlAvailable(&why);
}

TEST(LiveTest, TheChainTurnsTheSessionIntoScanFramesWithEveryOutput) {
  if (!HaveOpenGl()) GTEST_SKIP() << "no headless OpenGL here to render the session";
  const Studio& s = Prepared();
  TempFolder temp("live");
  const fs::path out = temp.path() / "run";
  // --lossless: every frame set is tracked and deformed, however loaded the
  // machine (live, a stage behind takes the newest: the crash test below).
  const RunResult run =
      RunScanimate(LiveArguments(s, out, PortBase()) + " --lossless --json --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("end-to-end latency"));

  const nlohmann::json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["frames"], kFrames);
  EXPECT_TRUE(report["lossless"].get<bool>());
  const int scans = report["scans"];
  EXPECT_EQ(scans, kFrames) << "every frame comes out";
  EXPECT_TRUE(report["in_order"].get<bool>());
  EXPECT_EQ(report["dropped"].get<int>(), 0);
  EXPECT_EQ(report["tracked_frames"].get<int>(), kFrames);
  EXPECT_GT(report["latency_median_ms"].get<double>(), 0.0);
  EXPECT_LE(report["latency_median_ms"].get<double>(), report["latency_p95_ms"].get<double>());
  EXPECT_LT(report["latency_p95_ms"].get<double>(), 30000.0);
  EXPECT_GT(report["fps"].get<double>(), 0.0);
  EXPECT_GT(report["retarget_startup_s"].get<double>(), 0.0);
  const Mesh scan = ReadMesh(s.scan / "scan.ply");
  EXPECT_EQ(report["scan_triangles"], scan.F.rows());
  // The tracked template is on the performer (the ground truth's joints):
  // a wrong camera, frame or clock would put it metres off. Every frame
  // tracked in order, it is as good as `scanimate track` with the same shape
  // on the same frames (74 mm on these four 160x120 views); a set that a
  // loaded machine completed late, tracked without that view, may cost a
  // little.
  ASSERT_TRUE(report["mpjpe_mm"].is_number()) << report.dump();
  const double offline_mm = OfflineJointErrorMm(s, temp.path() / "offline");
  EXPECT_LT(report["mpjpe_mm"].get<double>(), 1.1 * offline_mm + 2.0);
  EXPECT_TRUE(report["tracker_status"].is_object());
  EXPECT_EQ(report["acquire_status"].size(), 2u);

  // The scan stream, recorded: one PC2 frame and one PLY per scan frame,
  // the scan's triangles, and the body moved (not the rest pose).
  const PointCache cache = ReadPc2(out / "scan" / "animation.pc2");
  EXPECT_EQ(static_cast<int>(cache.frames.size()), scans);
  EXPECT_EQ(cache.num_points, scan.V.rows());
  int plys = 0;
  for (const auto& entry : fs::directory_iterator(out / "scan"))
    plys += entry.path().extension() == ".ply";
  EXPECT_EQ(plys, scans);
  EXPECT_GT((cache.frames.back() - cache.frames.front()).cwiseAbs().maxCoeff(), 0.05)
      << "the scan walks";
  // The tracked BVH reads back with one frame per pose received.
  const tracking::BvhMotion bvh = tracking::ReadBvh(out / "tracked.bvh");
  EXPECT_EQ(bvh.NumFrames(), report["tracked_frames"].get<int>());
  // The daemons' configs are where `scanimate status` reads them.
  for (const char* config : {"acquire-0.yaml", "acquire-1.yaml", "track.yaml", "retarget.yaml"})
    EXPECT_TRUE(fs::exists(out / "config" / config)) << config;
  // The preview: a video and a contact sheet that is not blank.
  EXPECT_EQ(report["preview_note"], "") << report["preview_note"];
  EXPECT_GT(fs::file_size(out / "preview.mp4"), 1000u);
  const cv::Mat sheet = ReadImageFile(out / "contact_sheet.png", ImageColour::kBgr);
  ASSERT_FALSE(sheet.empty());
  cv::Scalar mean, deviation;
  cv::meanStdDev(sheet, mean, deviation);
  EXPECT_GT(deviation[0] + deviation[1] + deviation[2], 10.0) << "the sheet is not one colour";

  // The last line is the figures as one JSON object.
  const std::string last = run.output.substr(run.output.rfind('{'));
  const nlohmann::json line = nlohmann::json::parse(last);
  for (const char* key : {"frames", "fps", "latency_median_ms", "latency_p95_ms", "dropped",
                          "mpjpe_mm", "scan_triangles"})
    EXPECT_TRUE(line.contains(key)) << key;
}

// A crash-test run of the prepared studio into TEMP/run, without the
// preview and the PLY frames: `options` names the crash (and the mode).
RunResult RunCrashTest(const TempFolder& temp, int port_offset, const std::string& options) {
  return RunScanimate(LiveArguments(Prepared(), temp.path() / "run", PortBase() + port_offset) +
                      " " + options + " --no-preview --no-ply --quiet");
}

// The tracker killed half-way and started again, as systemd would: the
// scans carry on after it.
TEST(LiveTest, TheChainCarriesOnAfterTheTrackerIsKilled) {
  if (!HaveOpenGl()) GTEST_SKIP() << "no headless OpenGL here to render the session";
  TempFolder temp("live_crash");
  const fs::path out = temp.path() / "run";
  const RunResult run = RunCrashTest(temp, 25, "--crash tracker@0.8");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["restarts"], 1);
  const PointCache cache = ReadPc2(out / "scan" / "animation.pc2");
  EXPECT_EQ(static_cast<int>(cache.frames.size()), report["scans"].get<int>());
  // The status is the restarted tracker's: what it published came after
  // the crash (0.8 s, frame 20).
  ASSERT_TRUE(report["tracker_status"].is_object()) << report.dump();
  EXPECT_GT(report["tracker_status"]["published"].get<int>(), 0)
      << "the restarted tracker published";
  // Its first poses may go out before this run's subscriber has
  // reconnected to it; of several, some come.
  if (report["tracker_status"]["published"].get<int>() > 5) {
    ASSERT_TRUE(report["resume_s"].is_number()) << report.dump();
    EXPECT_GT(report["resume_s"].get<double>(), 0.0);
    EXPECT_THAT(run.output, HasSubstr("s after the kill"));
  }
  EXPECT_FALSE(fs::exists(out / "preview.mp4"));
}

// The first host's acquire daemon killed half-way and started again,
// lossless: its replay goes on from the frame due then, as a camera would,
// so the frames due while it was down are lost. The tracker counts the
// loss (its incomplete sets, fitted from the other host's views), and
// every frame set still comes out, in order.
TEST(LiveTest, TheChainCarriesOnAfterAnAcquireDaemonIsKilled) {
  if (!HaveOpenGl()) GTEST_SKIP() << "no headless OpenGL here to render the session";
  TempFolder temp("live_crash_acquire");
  const fs::path out = temp.path() / "run";
  const RunResult run = RunCrashTest(temp, 50, "--lossless --crash acquire@0.5");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["restarts"], 1);
  EXPECT_EQ(report["scans"].get<int>(), kFrames) << report.dump();
  EXPECT_EQ(report["tracked_frames"].get<int>(), kFrames);
  EXPECT_TRUE(report["in_order"].get<bool>());
  // On a loaded machine the restarted daemon may come up after the 2 s
  // replay's end (its start-up measured 0.2 s quiet): then it publishes
  // nothing, and the tracker still counts every set it missed.
  if (!report["resume_s"].is_null()) {
    EXPECT_GT(report["resume_s"].get<double>(), 0.0);
  }
  ASSERT_TRUE(report["tracker_status"].is_object()) << report.dump();
  EXPECT_GT(report["tracker_status"]["incomplete_sets"].get<int>(), 0)
      << "the tracker counts the sets the killed daemon's cameras missed";
  ASSERT_TRUE(report["acquire_status"][0].is_object()) << report.dump();
  // The status is the restarted daemon's: it sent none of the frames due
  // before it started.
  for (const nlohmann::json& camera : report["acquire_status"][0]["cameras"])
    EXPECT_LT(camera["published"].get<int>(), kFrames);
}

// The retarget daemon killed half-way and started again, lossless: it
// factorises again meanwhile, the poses sent then are lost and counted as
// dropped (never silently), and the scans that came are in order.
TEST(LiveTest, TheChainCarriesOnAfterTheRetargetDaemonIsKilled) {
  if (!HaveOpenGl()) GTEST_SKIP() << "no headless OpenGL here to render the session";
  TempFolder temp("live_crash_retarget");
  const fs::path out = temp.path() / "run";
  const RunResult run = RunCrashTest(temp, 75, "--lossless --crash retarget@1.2");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("1 daemon restart(s)"));
  const nlohmann::json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["restarts"], 1);
  // Every pose reached this run (the tracker was not touched); each one
  // without its scan frame is a dropped frame.
  EXPECT_EQ(report["tracked_frames"].get<int>(), kFrames);
  const int scans = report["scans"];
  EXPECT_GT(scans, 0);
  EXPECT_EQ(scans + report["dropped"].get<int>(), kFrames);
  EXPECT_TRUE(report["in_order"].get<bool>());
  // The status is the restarted daemon's (it came up and answers); whether
  // it still had poses to deform depends on how soon the loaded machine
  // started it and how soon the tracker was through (CI: none were left).
  ASSERT_TRUE(report["retarget_status"].is_object()) << report.dump();
  EXPECT_LE(report["retarget_status"]["frames_out"].get<int>(), scans);
  const PointCache cache = ReadPc2(out / "scan" / "animation.pc2");
  EXPECT_EQ(static_cast<int>(cache.frames.size()), scans);
}

TEST(LiveTest, BadInputExitsTwoNamingTheFile) {
  if (!HaveOpenGl()) GTEST_SKIP() << "no headless OpenGL here to render the session";
  const Studio& s = Prepared();
  TempFolder temp("live_bad");
  const RunResult no_shape =
      RunScanimate("live " + Quote(s.session) + " --tracked " + Quote(temp.path()) + " --scan " +
                   Quote(s.scan / "scan.ply") + " --out " + Quote(temp.path() / "a"));
  EXPECT_EQ(no_shape.exit_code, 2) << no_shape.output;
  EXPECT_THAT(no_shape.output, HasSubstr("shape.json"));
  fs::create_directories(temp.path() / "full");
  std::ofstream(temp.path() / "full" / "x") << "earlier";
  const RunResult full = RunScanimate(LiveArguments(s, temp.path() / "full", PortBase() + 50));
  EXPECT_EQ(full.exit_code, 2) << full.output;
  EXPECT_THAT(full.output, HasSubstr("holds an earlier run"));
  const RunResult crash =
      RunScanimate(LiveArguments(s, temp.path() / "b", PortBase() + 50) + " --crash recorder@1");
  EXPECT_EQ(crash.exit_code, 2) << crash.output;
  EXPECT_THAT(crash.output, HasSubstr("acquire, tracker or retarget"));
  EXPECT_FALSE(fs::exists(temp.path() / "b")) << "nothing is written for a refused run";
}

}  // namespace
}  // namespace scanimate::live
