// `scanimate calibrate live` against a real acquire daemon: the simulator's
// board footage replayed as four cameras with previews, on loopback. The
// live view must see the board in every camera, fit its intrinsics, and
// find the true calibration holding.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "scanimate/calibration/board.h"
#include "scanimate/calibration/live.h"
#include "scanimate/core/camera.h"
#include "scanimate/core/session.h"

#include "scanimate/sim/renderer.h"
#include "scanimate/sim/studio.h"
#include "testing/run_program.h"
#include "testing/spawn.h"
#include "testing/temp_folder.h"

namespace scanimate::calibration {
namespace {

namespace fs = std::filesystem;
using test_support::Quote;
using test_support::RunCommand;
using test_support::SpawnLogged;
using test_support::TempFolder;

// Stops (SIGTERM, then SIGKILL after 10 s) and reaps the daemon however the
// test leaves.
struct StopOnExit {
  pid_t pid;
  ~StopOnExit() {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    for (int i = 0; i < 500 && waitpid(pid, nullptr, WNOHANG) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (waitpid(pid, nullptr, WNOHANG) == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

// Board footage for four cameras, written once per test binary.
const fs::path& BoardSession() {
  static const TempFolder folder("calibrate_live_session");
  static const fs::path session = [] {
    sim::CalibrationFootageOptions footage;
    footage.num_frames = 40;
    footage.close_ups_per_camera = 2;
    footage.studio.sensor_noise_sigma = 1.0;
    const fs::path path = folder / "session";
    sim::WriteCalibrationSession(footage, path);
    return path;
  }();
  return session;
}

// An acquire daemon replaying cameras 0..3 of BoardSession() in a loop,
// publishing on `port`, with previews of `preview_side` (0: none).
fs::path WriteAcquireConfig(const fs::path& folder, int port, int preview_side) {
  const fs::path& session = BoardSession();
  std::string config = "host: board\n";
  config += "publish: tcp://127.0.0.1:" + std::to_string(port) + "\n";
  config += "control: tcp://127.0.0.1:" + std::to_string(port + 1) + "\n";
  config += "preview:\n  max_side: " + std::to_string(preview_side) + "\n  quality: 90\n";
  config += "cameras:\n";
  for (int c = 0; c < 4; ++c) {
    const std::string name = "cam" + std::to_string(c);
    config += "  - name: " + name + "\n    uri: replay://" + session.string() +
              "?camera=" + std::to_string(c) + "&loop=1\n    rig_index: " + std::to_string(c) +
              "\n    background: " + (session / "background" / (name + ".png")).string() + "\n";
  }
  const fs::path file = folder / "acquire.yaml";
  std::ofstream(file) << config;
  return file;
}

TEST(CalibrateLiveTest, SeesTheBoardInEveryCameraFitsItAndFindsTheCalibrationHolding) {
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why;
  TempFolder temp("calibrate_live");
  const fs::path& session = BoardSession();
  const int port = 25600 + static_cast<int>(getpid() % 200) * 4;
  const StopOnExit daemon{SpawnLogged(
      {SCANIMATE_EXE, "acquire", "--config", WriteAcquireConfig(temp.path(), port, 640).string()},
      temp / "acquire.log")};
  const fs::path report = temp / "report";
  const test_support::RunResult live =
      RunCommand(std::string(SCANIMATE_EXE) +
                 " calibrate live --connect tcp://127.0.0.1:" + std::to_string(port) +
                 " --board-json " + Quote(session / "groundtruth" / "board.json") +
                 " --calibration " + Quote(session / "groundtruth" / "calibration.yaml") +
                 " --seconds 8 --interval 2 --report " + Quote(report));
  ASSERT_EQ(live.exit_code, 0) << live.output;
  // The last update: one line per camera.
  for (int c = 0; c < 4; ++c) {
    const std::string name = "cam" + std::to_string(c);
    const std::regex line("calibrate live: " + name +
                          ": (\\d+) previews, board in (\\d+) of (\\d+) looked at, (\\d+) views; "
                          "rms ([0-9.]+) px, coverage (\\d+)/48([^\\n]*)");
    std::smatch last;
    for (auto it = std::sregex_iterator(live.output.begin(), live.output.end(), line);
         it != std::sregex_iterator(); ++it)
      last = *it;
    ASSERT_FALSE(last.empty()) << name << " has no fitted line:\n" << live.output;
    EXPECT_GT(std::stoi(last[1]), 50) << last.str();   // previews came
    EXPECT_GT(std::stoi(last[2]), 3) << last.str();    // the board was found
    EXPECT_GE(std::stoi(last[4]), 4) << last.str();    // views kept
    EXPECT_LT(std::stod(last[5]), 1.0) << last.str();  // the fit explains them
    EXPECT_GT(std::stoi(last[6]), 8) << last.str();    // cells covered
    // The stored calibration is the truth: no camera has moved.
    EXPECT_EQ(last[7].str().find("moved"), std::string::npos) << last.str();
    EXPECT_TRUE(fs::exists(report / ("coverage_" + name + ".png"))) << name;
  }
  EXPECT_NE(live.output.find("drift: ok: "), std::string::npos) << live.output;
}

TEST(CalibrateLiveTest, ADaemonWithoutPreviewsIsNamedAndABadEndpointRefused) {
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why;
  TempFolder temp("calibrate_live");
  const int port = 25600 + static_cast<int>(getpid() % 200) * 4 + 2;
  const StopOnExit daemon{SpawnLogged(
      {SCANIMATE_EXE, "acquire", "--config", WriteAcquireConfig(temp.path(), port, 0).string()},
      temp / "acquire.log")};
  const test_support::RunResult live =
      RunCommand(std::string(SCANIMATE_EXE) + " calibrate live --connect tcp://127.0.0.1:" +
                 std::to_string(port) + " --checkerboard 4x7 --square-mm 60 --seconds 4");
  EXPECT_EQ(live.exit_code, 0) << live.output;
  EXPECT_NE(live.output.find("sends no preview: set preview.max_side"), std::string::npos)
      << live.output;
  const test_support::RunResult bad = RunCommand(std::string(SCANIMATE_EXE) +
                                                 " calibrate live --connect tcp://127.0.0.1:99999 "
                                                 "--checkerboard 4x7 --square-mm 60 --seconds 1");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("99999"), std::string::npos) << bad.output;
}

TEST(CalibrateCheckTest, TheProgramSaysWhichCameraMovedAndExitsWithTwo) {
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why;
  TempFolder temp("calibrate_check");
  const fs::path& session = BoardSession();
  const fs::path truth = session / "groundtruth" / "calibration.yaml";
  const std::string check = std::string(SCANIMATE_EXE) + " calibrate check " + Quote(session) +
                            " --board-json " + Quote(session / "groundtruth" / "board.json") +
                            " --quiet --calibration ";
  const test_support::RunResult holds = RunCommand(check + Quote(truth));
  EXPECT_EQ(holds.exit_code, 0) << holds.output;
  EXPECT_NE(holds.output.find("holds for"), std::string::npos) << holds.output;
  EXPECT_EQ(holds.output.find("moved"), std::string::npos) << holds.output;

  // cam2 turned by 0.6 degrees about its own centre.
  Calibration bumped = ReadCalibration(truth);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.6 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  bumped.cameras[2].rotation_cam_from_world = turn * bumped.cameras[2].rotation_cam_from_world;
  bumped.cameras[2].translation_cam_from_world =
      turn * bumped.cameras[2].translation_cam_from_world;
  WriteCalibration(temp / "bumped.yaml", bumped);
  const test_support::RunResult moved =
      RunCommand(check + Quote(temp / "bumped.yaml") + " --report " + Quote(temp / "report"));
  EXPECT_EQ(moved.exit_code, 2) << moved.output;
  std::ifstream report(temp / "report" / "check.txt");
  const std::string written((std::istreambuf_iterator<char>(report)), {});
  EXPECT_NE(written.find("cam2: moved: "), std::string::npos) << written;
  EXPECT_NE(written.find("cam0: ok: "), std::string::npos) << written;
  EXPECT_NE(moved.output.find("cam2: moved: "), std::string::npos) << moved.output;
  EXPECT_NE(moved.output.find("1 of 8 cameras moved"), std::string::npos) << moved.output;

  const test_support::RunResult missing = RunCommand(check + Quote(temp / "none.yaml"));
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("none.yaml: no calibration to check"), std::string::npos)
      << missing.output;
}

TEST(LiveCalibrationTest, ABoardWavedForLongKeepsTheViewsThatCoverTheImage) {
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why;
  const SessionReader session(BoardSession());
  LiveOptions options;
  options.detect_every = 1;
  options.min_move = 0;  // every board found is kept
  options.max_intrinsic_views = 4;
  LiveCalibration live(ReadBoardJson(session.GroundTruthPath("board.json")), std::nullopt, options);
  std::int64_t frame = 0;
  int most = 0;
  for (int pass = 0; pass < 4; ++pass) {
    for (std::size_t k = 0; k < session.frames(0).size(); ++k) {
      const cv::Mat image = session.ReadFrame(0, k);
      live.AddPreview(0, frame++, image, image.size());
      const std::vector<LiveCameraState> states = live.Update();
      ASSERT_EQ(states.size(), 1u);
      most = std::max(most, states[0].views);
    }
  }
  const LiveCameraState state = live.Update()[0];
  EXPECT_GT(state.accepted, 16) << "the board must be found often enough to prune";
  EXPECT_LE(most, 16);  // never more than 4x a fit's views
  EXPECT_GE(state.views, 8);
  EXPECT_GE(state.rms_px, 0);
  EXPECT_LT(state.rms_px, 1.0);
}

}  // namespace
}  // namespace scanimate::calibration
