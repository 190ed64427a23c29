// Runs the real `scanimate` executable (and scripts/demo) as processes.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/mesh_check.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/session.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/offline.h"
#include "scanimate/retarget/retargeter.h"
#include "testing/run_program.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

using test_support::Quote;
using test_support::RunCommand;
using test_support::RunResult;

class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ =
        new fs::path(fs::temp_directory_path() / ("scanimate_cli_" + std::to_string(::getpid())));
    fs::create_directories(*folder_);
    const RunResult example = RunCommand(std::string(SCANIMATE_EXE) + " example --out " +
                                         Quote(Input()) + " --frames 5 --target-triangles 2000");
    ASSERT_EQ(example.exit_code, 0) << example.output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*folder_);
    delete folder_;
  }
  static fs::path Input() { return *folder_ / "input"; }
  static std::string Retarget(const fs::path& out, const std::string& extra = "",
                              const fs::path& correspondences = Input() / "correspondences.json",
                              const fs::path& target = Input() / "target.ply",
                              const fs::path& poses = Input() / "template_poses.pc2") {
    return std::string(SCANIMATE_EXE) + " retarget --quiet --template-ref " +
           Quote(Input() / "template_reference.obj") + " --template-poses " + Quote(poses) +
           " --target " + Quote(target) + " --correspondences " + Quote(correspondences) +
           " --out " + Quote(out) + " " + extra;
  }
  static size_t CountEntries(const fs::path& folder) {
    if (!fs::exists(folder)) return 0;
    return std::distance(fs::directory_iterator(folder), fs::directory_iterator());
  }
  static fs::path* folder_;
};
fs::path* CliTest::folder_ = nullptr;

TEST_F(CliTest, UsageErrorsExitWithTwo) {
  RunResult r = RunCommand(SCANIMATE_EXE);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("subcommand"));
  r = RunCommand(std::string(SCANIMATE_EXE) + " retarget --target x.ply");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("--template-ref"));
  // Every choice, count and number is checked before any work, named, with
  // no CLI11 internals; nothing is created.
  const struct {
    std::string arguments, message;
  } bad_options[] = {
      {"--format fbx", "'fbx' is not one of ply, obj, pc2"},
      {"--method fastest", "'fastest' is not one of fast, direct"},
      {"--ordering colamd", "'colamd' is not one of auto, amd, metis"},
      {"--translation root", "'root' is not one of markers, none"},
      {"--threads 100000", "--threads"},
      {"--threads -1", "--threads"},
      {"--body-scale nan", "--body-scale"},
      {"--body-scale 1e400", "--body-scale"},
  };
  for (const auto& bad : bad_options) {
    r = RunCommand(Retarget(*folder_ / "unused", bad.arguments));
    EXPECT_EQ(r.exit_code, 2) << bad.arguments << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(bad.message)) << bad.arguments;
    EXPECT_THAT(r.output, Not(HasSubstr("Could not convert"))) << bad.arguments;
    EXPECT_FALSE(fs::exists(*folder_ / "unused")) << bad.arguments;
  }
  r = RunCommand(std::string(SCANIMATE_EXE) + " --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("retarget"));
}

TEST_F(CliTest, WritesOneFilePerFrameInEachFormat) {
  const Mesh target = ReadMesh(Input() / "target.ply");
  for (const std::string format : {"ply", "obj"}) {
    const fs::path out = *folder_ / ("frames_" + format);
    const RunResult r = RunCommand(Retarget(out, "--format " + format));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("5 frames"));
    EXPECT_EQ(CountEntries(out), 5u) << "no staging folder or stray files left";
    for (int frame = 0; frame < 5; ++frame) {
      char name[16];
      std::snprintf(name, sizeof(name), "%06d.%s", frame, format.c_str());
      const Mesh mesh = ReadMesh(out / name);
      EXPECT_EQ(mesh.V.rows(), target.V.rows());
      EXPECT_EQ(mesh.F, target.F);
      EXPECT_TRUE(mesh.V.allFinite());
    }
  }
}

TEST_F(CliTest, PointCacheMatchesTheLibrary) {
  const fs::path out = *folder_ / "pc2";
  const RunResult r = RunCommand(Retarget(out, "--format pc2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const PointCache cache = ReadPc2(out / "animation.pc2");
  const Mesh rest = ReadMesh(out / "rest.obj");
  const Mesh target = ReadMesh(Input() / "target.ply");
  ASSERT_EQ(cache.frames.size(), 5u);
  ASSERT_EQ(cache.num_points, target.V.rows());
  EXPECT_EQ(rest.F, target.F);
  // The same job through the library gives the same frames (PC2 holds floats).
  const Mesh reference = ReadMesh(Input() / "template_reference.obj");
  retarget::Retargeter retargeter(target, reference,
                                  retarget::ReadCorrespondences(Input() / "correspondences.json"));
  const auto poses = retarget::ReadTemplatePoses(Input() / "template_poses.pc2", reference);
  const double diagonal = BoundingBoxDiagonal(target.V);
  for (size_t frame = 0; frame < poses.size(); ++frame) {
    const Vertices expected = retargeter.Deform(poses[frame]);
    EXPECT_LT((cache.frames[frame] - expected).rowwise().norm().maxCoeff(), 1e-6 * diagonal);
  }
}

TEST_F(CliTest, RefusesToMixWithEarlierOutputUnlessOverwriting) {
  const fs::path out = *folder_ / "again";
  ASSERT_EQ(RunCommand(Retarget(out)).exit_code, 0);
  RunResult r = RunCommand(Retarget(out));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, AllOf(HasSubstr("already holds output"), HasSubstr("--overwrite")));
  r = RunCommand(Retarget(out, "--overwrite --format pc2"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(CountEntries(out), 2u) << "the earlier frames are replaced, not mixed in";
}

TEST_F(CliTest, BadInputNamesTheFileAndWritesNothing) {
  const fs::path out = *folder_ / "bad";
  // Correspondences with a target triangle out of range.
  const fs::path markers = *folder_ / "bad_markers.json";
  std::ofstream(markers) << R"({"version": 1, "pairs": [{"template": 0, "target": 99999999}]})";
  RunResult r = RunCommand(Retarget(out, "", markers));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output,
              AllOf(HasSubstr("bad_markers.json"), HasSubstr("pair 0"), HasSubstr("out of range")));
  EXPECT_EQ(CountEntries(out), 0u);

  // A target that is not a mesh.
  const fs::path garbage = *folder_ / "garbage.ply";
  std::ofstream(garbage) << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n";
  r = RunCommand(Retarget(out, "", Input() / "correspondences.json", garbage));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("garbage.ply"));

  // A pose folder whose second frame has other connectivity.
  const fs::path poses = *folder_ / "poses";
  fs::create_directories(poses);
  Mesh reference = ReadMesh(Input() / "template_reference.obj");
  WriteMesh(poses / "a.obj", reference);
  reference.F.row(0).reverseInPlace();
  WriteMesh(poses / "b.obj", reference);
  r = RunCommand(
      Retarget(out, "", Input() / "correspondences.json", Input() / "target.ply", poses));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, AllOf(HasSubstr("b.obj"), HasSubstr("connectivity differs")));

  // A missing file.
  r = RunCommand(Retarget(out, "", *folder_ / "missing.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("missing.json"));
  EXPECT_EQ(CountEntries(out), 0u);
}

TEST_F(CliTest, AnUnusableOutputLocationIsBadInputBeforeAnyWork) {
  const std::string long_part(300, 'x');
  const std::string long_path = (*folder_ / std::string(4100, 'y')).string();
  for (const std::string& out :
       {std::string(""), std::string("/proc/x"), long_path, (*folder_ / long_part).string()}) {
    const RunResult r = RunCommand(Retarget(out));
    EXPECT_EQ(r.exit_code, 2) << out.substr(0, 60) << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr("--out")) << out.substr(0, 60);
    EXPECT_THAT(r.output, Not(HasSubstr("frames"))) << "refused before computing";
  }
}

TEST_F(CliTest, AFailedRunLeavesNoOutputFolderAndAnEmptyTargetIsNamed) {
  const fs::path out = *folder_ / "never";
  const fs::path markers = *folder_ / "foreign_markers.json";
  std::ofstream(markers) << R"({"version": 1, "pairs": [{"template": 0, "target": 99999999}]})";
  RunResult r = RunCommand(Retarget(out, "", markers));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(out)) << "validate first, create last";

  const fs::path empty = *folder_ / "empty.ply";
  std::ofstream(empty) << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                          "property float y\nproperty float z\nelement face 0\n"
                          "property list uchar int vertex_indices\nend_header\n";
  r = RunCommand(Retarget(out, "", Input() / "correspondences.json", empty));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("empty.ply: no triangles"));
  EXPECT_LT(r.output.size(), 400u);
  EXPECT_FALSE(fs::exists(out));
}

// Signals to a real `scanimate retarget` while it writes frames: TERM and INT
// stop it with a message and leave no staging folder; after a KILL (which no
// process can handle) the next run into the folder removes the leftover.
class RetargetSignalTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    input_ = new fs::path(fs::temp_directory_path() /
                          ("scanimate_signal_" + std::to_string(::getpid())));
    // Enough frames that the run is still writing them when the signal comes.
    const RunResult example =
        RunCommand(std::string(SCANIMATE_EXE) + " example --out " + Quote(*input_) +
                   " --frames 1000 --target-triangles 10000");
    ASSERT_EQ(example.exit_code, 0) << example.output;
    // A short take with the same template, for a run that must finish.
    const RunResult small =
        RunCommand(std::string(SCANIMATE_EXE) + " example --out " + Quote(*input_ / "small") +
                   " --frames 3 --target-triangles 2000");
    ASSERT_EQ(small.exit_code, 0) << small.output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*input_);
    delete input_;
  }
  // Starts the retarget (exec'd by the shell, so the PID is scanimate's) and
  // waits, bounded, until its staging folder exists. It writes 1000 OBJ
  // files on one thread, seconds of work on any machine, so it is still
  // running when the test looks (a PC2 of the same take once finished too
  // soon on a fast machine); the test stops it long before it ends.
  pid_t StartAndWaitForStaging(const fs::path& out, const fs::path& log) {
    const std::string command =
        "exec " + std::string(SCANIMATE_EXE) + " retarget --quiet --template-ref " +
        Quote(*input_ / "template_reference.obj") + " --template-poses " +
        Quote(*input_ / "template_poses.pc2") + " --target " + Quote(*input_ / "target.ply") +
        " --correspondences " + Quote(*input_ / "correspondences.json") + " --out " + Quote(out) +
        " --format obj --threads 1 > " + Quote(log) + " 2>&1";
    const pid_t child = fork();
    if (child == 0) {
      execl("/bin/sh", "sh", "-c", command.c_str(), nullptr);
      _exit(127);
    }
    staging_ = out / (".scanimate-partial-" + std::to_string(child));
    for (int k = 0; k < 120000 && !fs::exists(staging_); ++k) {
      if (waitpid(child, nullptr, WNOHANG) == child) {
        ADD_FAILURE() << "retarget ended before its staging folder was seen";
        return -1;
      }
      usleep(1000);
    }
    EXPECT_TRUE(fs::exists(staging_));
    return child;
  }
  static int Wait(pid_t child, int* signal_number) {
    int status = 0;
    waitpid(child, &status, 0);
    *signal_number = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  static std::string Read(const fs::path& file) {
    std::ifstream in(file);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  static fs::path* input_;
  test_support::TempFolder folder_{"retarget_signal"};
  fs::path staging_;
};
fs::path* RetargetSignalTest::input_ = nullptr;

TEST_F(RetargetSignalTest, TermAndIntStopTheRunAndRemoveStaging) {
  for (const int signal_number : {SIGTERM, SIGINT}) {
    const fs::path out = folder_ / ("out_" + std::to_string(signal_number));
    const fs::path log = folder_ / "log.txt";
    const pid_t child = StartAndWaitForStaging(out, log);
    ASSERT_GT(child, 0);
    kill(child, signal_number);
    int killed_by = 0;
    const int exit_code = Wait(child, &killed_by);
    const std::string output = Read(log);
    EXPECT_EQ(exit_code, 128 + signal_number) << output;
    EXPECT_EQ(killed_by, 0) << "the signal was handled";
    EXPECT_THAT(output, HasSubstr(signal_number == SIGINT ? "interrupted" : "terminated"));
    EXPECT_FALSE(fs::exists(staging_));
    EXPECT_FALSE(fs::exists(out)) << "nothing written, the folder it created removed";
  }
}

TEST_F(RetargetSignalTest, TheNextRunRemovesWhatAKilledRunLeft) {
  const fs::path out = folder_ / "killed";
  const pid_t child = StartAndWaitForStaging(out, folder_ / "log.txt");
  ASSERT_GT(child, 0);
  kill(child, SIGKILL);
  int killed_by = 0;
  Wait(child, &killed_by);
  EXPECT_EQ(killed_by, SIGKILL);
  const fs::path leftover = staging_;
  ASSERT_TRUE(fs::exists(leftover)) << "SIGKILL cannot be handled: the staging stays";
  // A later run (a small job into the same folder) removes it.
  const fs::path small = *input_ / "small";
  const RunResult r =
      RunCommand(std::string(SCANIMATE_EXE) + " retarget --quiet --template-ref " +
                 Quote(small / "template_reference.obj") + " --template-poses " +
                 Quote(small / "template_poses.pc2") + " --target " + Quote(small / "target.ply") +
                 " --correspondences " + Quote(small / "correspondences.json") + " --out " +
                 Quote(out) + " --format pc2");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(leftover));
}

// `scanimate sim` and `scanimate scan` as a user runs them.
TEST(ExampleCommand, BoundsEveryCountAndCreatesNothingOnBadInput) {
  const test_support::TempFolder folder("example");
  for (const std::string bad : {"--frames -1", "--frames 100000000", "--segments 1",
                                "--target-triangles 10", "--seed -3"}) {
    const RunResult r = RunCommand(std::string(SCANIMATE_EXE) + " example " + bad + " --out " +
                                   Quote(folder.path() / "out"));
    EXPECT_EQ(r.exit_code, 2) << bad << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(bad.substr(0, bad.find(' ')))) << bad;
    EXPECT_FALSE(fs::exists(folder.path() / "out")) << bad;
  }
  const RunResult proc = RunCommand(std::string(SCANIMATE_EXE) + " example --out /proc/x");
  EXPECT_EQ(proc.exit_code, 2) << proc.output;
  EXPECT_THAT(proc.output, HasSubstr("--out"));
}

TEST(SimCommand, WritesASessionAndNamesBadSettings) {
  const test_support::TempFolder folder("sim");
  const std::string sim =
      std::string(SCANIMATE_EXE) + " sim --quiet --width 160 --height 120 --triangles 20000 ";
  const RunResult ok = RunCommand(sim + "--frames 3 --drop-rate 0.2 --dark 1:0:2 --out " +
                                  Quote(folder.path() / "session"));
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_THAT(ok.output,
              AllOf(HasSubstr("3 frame sets x 8 cameras"), HasSubstr("session written to")));
  EXPECT_TRUE(fs::exists(folder.path() / "session" / "calibration.yaml"));
  EXPECT_TRUE(fs::exists(folder.path() / "session" / "groundtruth" / "template_poses.pc2"));

  // An existing session is never overwritten.
  const RunResult again = RunCommand(sim + "--frames 1 --out " + Quote(folder.path() / "session"));
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.output, HasSubstr("not empty"));

  struct BadCase {
    std::string arguments;
    std::string message;
  };
  for (const BadCase& bad : std::vector<BadCase>{
           {"--dark 9:0", "--dark: camera 9 is not in 0..7"},
           {"--disconnect 2:5:3", "--disconnect: the frame range of '2:5:3' is empty"},
           {"--lighting-change 10", "--lighting-change: expected FRAME:GAIN"},
           {"--lighting-change 10:nan", "--lighting-change: 'nan' is not a finite number"},
           {"--drop-rate 2", "2 is above the maximum 1"},
           {"--flicker nan", "NaN is refused"},
           {"--jitter-ms 1e400", "out of range"},
           {"--frames -1", "-1 is below the minimum 0"},
           {"--width 100000", "100000 is above the maximum 1920"},
           {"--performer nobody", "nobody"},
           {"--motion /no/such/clip.bvh", "/no/such/clip.bvh"},
           {"--calibration-board round", "'round' is not one of charuco, checkerboard"},
           {"--rest-pose x", "'x' is not one of a, t"},
           {"--cameras 0", "0 is below the minimum 1"},
       }) {
    const RunResult r = RunCommand(sim + bad.arguments + " --out " + Quote(folder.path() / "bad"));
    EXPECT_EQ(r.exit_code, 2) << bad.arguments << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(bad.message)) << bad.arguments;
    // Validate first, create last: a failed run leaves no output folder.
    EXPECT_FALSE(fs::exists(folder.path() / "bad")) << bad.arguments;
  }
  // An unusable output location is bad input, found before any rendering.
  const RunResult proc = RunCommand(sim + "--frames 1 --out /proc/scanimate_sim");
  EXPECT_EQ(proc.exit_code, 2) << proc.output;
  EXPECT_THAT(proc.output, HasSubstr("--out"));
}

// The horizontal extent of the ground truth's root path: the midpoint of
// its bounding box on the floor (x, z), metres.
std::array<double, 2> RootPathMidpoint(const fs::path& session) {
  const GroundTruthTable poses = SessionReader(session).ReadGroundTruthTable("poses");
  const auto column = [&poses](const std::string& name) {
    return static_cast<std::size_t>(std::find(poses.columns.begin(), poses.columns.end(), name) -
                                    poses.columns.begin());
  };
  std::array<double, 2> midpoint{};
  for (int axis = 0; axis < 2; ++axis) {
    const std::size_t c = column(axis == 0 ? "root_tx" : "root_tz");
    EXPECT_LT(c, poses.columns.size());
    if (c >= poses.columns.size() || poses.rows.empty()) continue;
    double low = poses.rows[0][c], high = low;
    for (const auto& row : poses.rows) {
      low = std::min(low, row[c]);
      high = std::max(high, row[c]);
    }
    midpoint[axis] = 0.5 * (low + high);
  }
  return midpoint;
}

TEST(SimCommand, CentreMotionCentresThePathOfTheRenderedFrames) {
  const test_support::TempFolder folder("sim_centre");
  const std::string sim = std::string(SCANIMATE_EXE) +
                          " sim --quiet --cameras 1 --width 64 --height 48 --triangles 20000 "
                          "--frames 40 --out ";
  const RunResult as_generated = RunCommand(sim + Quote(folder.path() / "a"));
  ASSERT_EQ(as_generated.exit_code, 0) << as_generated.output;
  const std::array<double, 2> before = RootPathMidpoint(folder.path() / "a");
  EXPECT_GT(std::hypot(before[0], before[1]), 0.05) << "the walk's path is off the centre";
  const RunResult centred = RunCommand(sim + Quote(folder.path() / "b") + " --centre-motion");
  ASSERT_EQ(centred.exit_code, 0) << centred.output;
  EXPECT_THAT(centred.output, HasSubstr("to centre its path"));
  const std::array<double, 2> after = RootPathMidpoint(folder.path() / "b");
  EXPECT_NEAR(after[0], 0.0, 1e-6);
  EXPECT_NEAR(after[1], 0.0, 1e-6);
}

TEST(ScanCommand, WritesAScanAndValidCorrespondencesFromASessionTemplate) {
  const test_support::TempFolder folder("scan");
  const RunResult session =
      RunCommand(std::string(SCANIMATE_EXE) +
                 " sim --quiet --width 160 --height 120 --triangles 20000 --frames 1 --out " +
                 Quote(folder.path() / "session"));
  ASSERT_EQ(session.exit_code, 0) << session.output;
  const RunResult r = RunCommand(
      std::string(SCANIMATE_EXE) + " scan --performer child --triangles 20000 --template " +
      Quote(folder.path() / "session") + " --out " + Quote(folder.path() / "scan"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Mesh scan = ReadMesh(folder.path() / "scan" / "scan.ply");
  const Mesh reference =
      ReadMesh(folder.path() / "session" / "groundtruth" / "template_reference.obj");
  const retarget::Correspondences c =
      retarget::ReadCorrespondences(folder.path() / "scan" / "correspondences.json");
  EXPECT_EQ(c.pairs.size(), 6u * 16u);
  EXPECT_NO_THROW(retarget::ValidateCorrespondences(c, reference, scan, "correspondences.json"));
  // A child is about 1.2 m tall.
  EXPECT_NEAR(scan.V.col(1).maxCoeff() - scan.V.col(1).minCoeff(), 1.2, 0.05);

  // A session without ground truth: refused before scan.ply is written.
  fs::copy(folder.path() / "session", folder.path() / "no_truth", fs::copy_options::recursive);
  fs::remove_all(folder.path() / "no_truth" / "groundtruth");
  const RunResult no_truth =
      RunCommand(std::string(SCANIMATE_EXE) + " scan --triangles 20000 --template " +
                 Quote(folder.path() / "no_truth") + " --out " + Quote(folder.path() / "scan3"));
  EXPECT_EQ(no_truth.exit_code, 2) << no_truth.output;
  EXPECT_FALSE(fs::exists(folder.path() / "scan3")) << "validate first, create last";
  const RunResult bad_count =
      RunCommand(std::string(SCANIMATE_EXE) + " scan --markers-per-segment 100000 --out " +
                 Quote(folder.path() / "scan4"));
  EXPECT_EQ(bad_count.exit_code, 2);
  EXPECT_THAT(bad_count.output, HasSubstr("--markers-per-segment"));
  EXPECT_FALSE(fs::exists(folder.path() / "scan4"));

  const RunResult missing =
      RunCommand(std::string(SCANIMATE_EXE) + " scan --triangles 20000 --template " +
                 Quote(folder.path() / "nowhere") + " --out " + Quote(folder.path() / "scan2"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.output, HasSubstr("nowhere"));
}

// A scan with more than a body, through `scanimate scan --performer FILE`
// and then `scanimate retarget` on a few frames of the session: what is not
// body is listed in fixed_components, said on stderr, and kept exactly at
// rest (to PC2's float32) while the body moves.
struct ScanWithParts {
  fs::path session, scan_folder;
  RunResult scan;
  Mesh mesh;  // scan.ply
  retarget::Correspondences correspondences;
  PointCache motion;
};

ScanWithParts ScanAndRetarget(const fs::path& folder, const fs::path& performer_file) {
  ScanWithParts r;
  r.session = folder / "session";
  const RunResult session = RunCommand(std::string(SCANIMATE_EXE) +
                                       " sim --quiet --width 160 --height 120 --triangles 20000 "
                                       "--duration 1 --frames 3 --out " +
                                       Quote(r.session));
  EXPECT_EQ(session.exit_code, 0) << session.output;
  r.scan_folder = folder / "scan";
  r.scan = RunCommand(std::string(SCANIMATE_EXE) + " scan --performer " + Quote(performer_file) +
                      " --template " + Quote(r.session) + " --out " + Quote(r.scan_folder));
  if (r.scan.exit_code != 0) return r;
  r.mesh = ReadMesh(r.scan_folder / "scan.ply");
  r.correspondences = retarget::ReadCorrespondences(r.scan_folder / "correspondences.json");
  const RunResult retarget = RunCommand(
      std::string(SCANIMATE_EXE) + " retarget --quiet --format pc2 --template-ref " +
      Quote(r.session / "groundtruth" / "template_reference.obj") + " --template-poses " +
      Quote(r.session / "groundtruth" / "template_poses.pc2") + " --target " +
      Quote(r.scan_folder / "scan.ply") + " --correspondences " +
      Quote(r.scan_folder / "correspondences.json") + " --out " + Quote(folder / "retargeted"));
  EXPECT_EQ(retarget.exit_code, 0) << retarget.output;
  if (retarget.exit_code == 0) r.motion = ReadPc2(folder / "retargeted" / "animation.pc2");
  return r;
}

// Vertices of the scan's components that hold the given triangles.
std::vector<int> ComponentVertices(const Mesh& mesh, const std::vector<int>& triangles) {
  const MeshReport report = CheckMesh(mesh);
  std::vector<char> wanted(report.num_components, 0);
  for (int t : triangles) wanted[report.vertex_component[mesh.F(t, 0)]] = 1;
  std::vector<int> vertices;
  for (int v = 0; v < mesh.V.rows(); ++v)
    if (wanted[report.vertex_component[v]]) vertices.push_back(v);
  return vertices;
}

void ExpectFixedAtRestAndTheBodyMoving(const ScanWithParts& r) {
  ASSERT_FALSE(r.correspondences.fixed_components.empty());
  ASSERT_GT(r.motion.frames.size(), 0u);
  ASSERT_EQ(r.motion.num_points, r.mesh.V.rows());
  std::vector<int> fixed_triangles;
  for (const auto& fixed : r.correspondences.fixed_components)
    fixed_triangles.push_back(fixed.target_triangle);
  const std::vector<int> fixed = ComponentVertices(r.mesh, fixed_triangles);
  ASSERT_FALSE(fixed.empty());
  double body_moved = 0;
  for (const auto& frame : r.motion.frames) {
    ASSERT_TRUE(frame.allFinite());
    for (int v : fixed) {
      // PC2 stores float32.
      EXPECT_LT((frame.row(v) - r.mesh.V.row(v)).norm(), 1e-6) << "vertex " << v;
    }
    body_moved = std::max(body_moved, (frame - r.mesh.V).rowwise().norm().maxCoeff());
  }
  EXPECT_GT(body_moved, 0.01) << "the body did not move";
}

TEST(ScanCommand, APedestalBelowTheFeetIsFixedAndKeptAtRestByTheRetarget) {
  // A generated body standing on a box that does not touch it (its own
  // component), written as the performer file.
  const test_support::TempFolder folder("scan_pedestal");
  const RunResult body =
      RunCommand(std::string(SCANIMATE_EXE) + " scan --performer average --triangles 20000 --out " +
                 Quote(folder.path() / "body"));
  ASSERT_EQ(body.exit_code, 0) << body.output;
  const Mesh person = ReadMesh(folder.path() / "body" / "scan.ply");
  Mesh box;
  box.V.resize(8, 3);
  for (int k = 0; k < 8; ++k)
    box.V.row(k) << (k & 1 ? 0.4 : -0.4), (k & 2 ? -0.01 : -0.15), (k & 4 ? 0.4 : -0.4);
  box.F.resize(12, 3);
  box.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6,
      1, 3, 5, 3, 7, 5;
  Mesh both;
  const auto n = person.V.rows();
  both.V.resize(n + 8, 3);
  both.V << person.V, box.V;
  both.F.resize(person.F.rows() + 12, 3);
  both.F << person.F, (box.F.array() + static_cast<int>(n)).matrix();
  const fs::path file = folder.path() / "on_a_box.ply";
  WriteMesh(file, both);

  const ScanWithParts r = ScanAndRetarget(folder.path(), file);
  ASSERT_EQ(r.scan.exit_code, 0) << r.scan.output;
  EXPECT_THAT(r.scan.output,
              AllOf(HasSubstr("component 1 (12 triangles"), HasSubstr("below the feet: fixed"),
                    HasSubstr("): the body: "), HasSubstr("1 fixed component")));
  ASSERT_EQ(r.correspondences.fixed_components.size(), 1u);
  EXPECT_EQ(r.correspondences.fixed_components[0].target_triangle, person.F.rows());
  EXPECT_EQ(r.correspondences.fixed_components[0].name, "below the feet");
  ExpectFixedAtRestAndTheBodyMoving(r);
}

TEST(ScanCommand, TheDancingGirlsLooseFragmentNoLongerBlocksTheScan) {
  const fs::path path = SCANIMATE_SHARED_DATA "/scans/DancingGirl.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const test_support::TempFolder folder("scan_dancing_girl");
  const ScanWithParts r = ScanAndRetarget(folder.path(), path);
  ASSERT_EQ(r.scan.exit_code, 0) << r.scan.output;
  // The statue and its base are one welded component; the other is a
  // fragment of 12 triangles, 9 mm from the statue's surface.
  EXPECT_THAT(r.scan.output,
              AllOf(HasSubstr("component 1 (12 triangles"), HasSubstr("containing triangle 3350"),
                    HasSubstr("a loose fragment: fixed (kept at rest)"),
                    HasSubstr("component 0 (19,282 triangles")));
  ASSERT_EQ(r.correspondences.fixed_components.size(), 1u);
  EXPECT_EQ(r.correspondences.fixed_components[0].target_triangle, 3350);
  ExpectFixedAtRestAndTheBodyMoving(r);
}

// scripts/demo on its small case, as CI runs it, against this build: a
// simulated session, the performer's shape tracked on its first second, a
// scan, and the session played live through the real daemons onto it.
TEST(Demo, SmallCaseRunsTheSimulatedStudioLiveOntoAScan) {
  const test_support::TempFolder folder("demo");
  const fs::path out = folder.path();
  const RunResult r =
      RunCommand("SCANIMATE_BUILD_DIR='" + std::string(SCANIMATE_BINARY_DIR) + "' '" +
                 std::string(SCANIMATE_SOURCE_DIR) + "/scripts/demo' --small --out " + Quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("demo live:"), HasSubstr("50 frame sets x 8 cameras"),
                              HasSubstr("end-to-end latency"), HasSubstr("dropped"),
                              HasSubstr("tracking error against the ground truth")));
  EXPECT_TRUE(fs::exists(out / "session" / "cam7" / "frames-000000.zst"));
  EXPECT_TRUE(fs::exists(out / "tracked" / "shape.json"));
  const fs::path live = out / "live";
  std::ifstream report_file(live / "report.json");
  const nlohmann::json report = nlohmann::json::parse(report_file);
  EXPECT_EQ(report["frames"], 50);
  // The demo runs --lossless: every frame comes out, in order, on any
  // machine, tracked as well as `scanimate track` tracks this session
  // (20 mm mean, 40 mm worst frame here; the tracker's goals are 20 and 60).
  EXPECT_TRUE(report["lossless"].get<bool>());
  const int scans = report["scans"];
  EXPECT_EQ(scans, 50);
  EXPECT_EQ(report["dropped"], 0);
  EXPECT_TRUE(report["in_order"].get<bool>());
  ASSERT_TRUE(report["mpjpe_mm"].is_number()) << report.dump();
  EXPECT_LT(report["mpjpe_mm"].get<double>(), 30.0);
  EXPECT_LT(report["worst_frame_mm"].get<double>(), 60.0);
  const PointCache cache = ReadPc2(live / "scan" / "animation.pc2");
  const Mesh scan = ReadMesh(out / "scan" / "scan.ply");
  ASSERT_EQ(static_cast<int>(cache.frames.size()), scans);
  ASSERT_EQ(cache.num_points, scan.V.rows());
  const double height = scan.V.col(1).maxCoeff() - scan.V.col(1).minCoeff();
  double largest_motion = 0;
  std::vector<double> lowest, heights;
  for (const auto& frame : cache.frames) {
    ASSERT_TRUE(frame.allFinite());
    largest_motion = std::max(largest_motion, (frame - scan.V).rowwise().norm().maxCoeff());
    // The scan walks, keeps its size and stays on the floor.
    EXPECT_NEAR(frame.col(1).maxCoeff() - frame.col(1).minCoeff(), height, 0.15 * height);
    EXPECT_NEAR(frame.col(1).minCoeff(), 0.0, 0.1);
    lowest.push_back(frame.col(1).minCoeff());
    heights.push_back(frame.col(1).maxCoeff() - frame.col(1).minCoeff());
  }
  // The median frame stands upright with its feet on the floor (here: 1 cm).
  std::sort(lowest.begin(), lowest.end());
  std::sort(heights.begin(), heights.end());
  EXPECT_NEAR(lowest[lowest.size() / 2], 0.0, 0.05);
  EXPECT_NEAR(heights[heights.size() / 2], height, 0.1 * height);
  EXPECT_GT(largest_motion, 0.05) << "the scan did not move";
  EXPECT_TRUE(fs::exists(live / "tracked.bvh"));
  EXPECT_TRUE(fs::exists(live / "preview.mp4")) << report["preview_note"];
  EXPECT_TRUE(fs::exists(live / "contact_sheet.png"));
}

}  // namespace
}  // namespace scanimate
