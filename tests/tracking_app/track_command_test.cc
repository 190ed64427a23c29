// `scanimate track SESSION --out DIR` as a user runs it: the real program on
// a small simulated session (4 cameras, 160x120, a few frames with drops),
// its output files, their columns, and its refusals.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/camera.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/session.h"
#include "scanimate/retarget/offline.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/pose_tables.h"
#include "scanimate/tracking/track_session.h"
#include "scanimate/tracking/tracker.h"
#include "testing/format_one_session.h"
#include "testing/run_program.h"
#include "testing/temp_folder.h"

namespace scanimate::tracking {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr int kCameras = 4;
constexpr int kFrames = 6;

using test_support::Quote;
using test_support::RunResult;

RunResult RunScanimate(const std::string& arguments) {
  return test_support::RunCommand(std::string(SCANIMATE_EXE) + " " + arguments);
}

// The lines of the program's output, but CLI11's "Run with --help" hint.
int MessageLines(const std::string& output) {
  int lines = 0;
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);)
    lines += !line.empty() && line.rfind("Run with --help", 0) != 0;
  return lines;
}

std::vector<std::string> ReadLines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<double> ParseRow(const std::string& line) {
  std::vector<double> values;
  std::istringstream in(line);
  for (std::string field; std::getline(in, field, ',');) values.push_back(std::stod(field));
  return values;
}

// A small simulated session (with ground truth), written once per binary:
// some frames dropped, so that frame sets are incomplete.
const fs::path& Session() {
  static const fs::path folder = [] {
    const fs::path path =
        fs::temp_directory_path() / ("scanimate_track_session_" + std::to_string(getpid()));
    fs::remove_all(path);
    sim::PersonOptions person;
    person.target_triangles = 20000;
    sim::WalkOptions walk;
    walk.duration_s = 2;
    sim::SimulationOptions options;
    options.rig.num_cameras = kCameras;
    options.rig.width = 160;
    options.rig.height = 120;
    options.num_frames = kFrames;
    options.faults.cameras.resize(kCameras);
    for (sim::CameraFaults& camera : options.faults.cameras) camera.drop_probability = 0.15;
    sim::StudioSimulation simulation(sim::GeneratePerson(person), sim::GenerateWalk(walk), options);
    sim::WriteSimulatedSession(simulation, path);
    return path;
  }();
  return folder;
}

struct SessionCleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(
        fs::temp_directory_path() / ("scanimate_track_session_" + std::to_string(getpid())),
        ignored);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new SessionCleanup);

std::string Track(const fs::path& session, const fs::path& out, const std::string& extra = "") {
  return "track " + Quote(session) + " --out " + Quote(out) + " --quiet " + extra;
}

fs::path CopyOfSession(const fs::path& folder) {
  const fs::path copy = folder / "session";
  fs::create_directories(folder);
  fs::copy(Session(), copy, fs::copy_options::recursive);
  return copy;
}

TEST(TrackCommand, WritesEveryOutputWithTheGroundTruthsColumns) {
  TempFolder temp("track_cmd");
  const fs::path out = temp / "out";
  const RunResult r = RunScanimate(Track(Session(), out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Exactly the output files: no staging folder or stray file left.
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(out)) names.insert(entry.path().filename());
  EXPECT_EQ(names,
            std::set<std::string>(std::begin(kTrackOutputFiles), std::end(kTrackOutputFiles)));
  EXPECT_THAT(r.output, HasSubstr("joint error against the ground truth: mean"));

  // The tables have the ground truth's columns, one row per rig frame (the
  // incomplete ones too).
  for (const char* table : {"poses.csv", "joints.csv"}) {
    const std::vector<std::string> ours = ReadLines(out / table);
    const std::vector<std::string> truth = ReadLines(Session() / "groundtruth" / table);
    ASSERT_FALSE(ours.empty());
    EXPECT_EQ(ours.front(), truth.front()) << table;
    EXPECT_EQ(ours.size(), kFrames + 1u) << table;
  }
  const std::vector<std::string> report = ReadLines(out / "report.csv");
  ASSERT_EQ(report.size(), kFrames + 1u);
  EXPECT_EQ(report.front(),
            "frame_index,energy,iou_cam0,iou_cam1,iou_cam2,iou_cam3,views_used,left_out,"
            "iterations,ms,lost,recovered,late");

  // The template and its poses are exactly what `scanimate retarget` takes.
  const Mesh reference = ReadMesh(out / "template_reference.obj");
  const std::vector<Vertices> poses =
      retarget::ReadTemplatePoses(out / "template_poses.pc2", reference);
  EXPECT_EQ(poses.size(), static_cast<std::size_t>(kFrames));

  // tracked.bvh read back by our BVH reader has joints.csv's joint
  // positions, within 1 mm.
  const BvhMotion bvh = ReadBvh(out / "tracked.bvh");
  ASSERT_EQ(bvh.NumFrames(), kFrames);
  const std::vector<std::string> joints = ReadLines(out / "joints.csv");
  for (int frame = 0; frame < kFrames; ++frame) {
    const std::vector<double> row = ParseRow(joints[frame + 1]);
    const std::vector<Eigen::Vector3d> positions = BvhJointPositions(bvh, frame);
    for (int bone = 0; bone < kNumBones; ++bone) {
      const int joint = bvh.FindJoint(JointName(bone));
      ASSERT_GE(joint, 0) << JointName(bone);
      const Eigen::Vector3d expected(row[1 + 3 * bone], row[2 + 3 * bone], row[3 + 3 * bone]);
      EXPECT_LT((positions[joint] - expected).norm(), 1e-3)
          << "frame " << frame << " " << JointName(bone);
    }
  }
  // shape.json reads as a shape.
  EXPECT_NO_THROW(ReadPerformerShape(out / "shape.json"));

  // Running again into the same folder is refused unless asked for.
  const RunResult again = RunScanimate(Track(Session(), out));
  EXPECT_EQ(again.exit_code, 2) << again.output;
  EXPECT_THAT(again.output, HasSubstr("already holds output"));
  const RunResult overwrite = RunScanimate(Track(Session(), out, "--overwrite --frames 1"));
  EXPECT_EQ(overwrite.exit_code, 0) << overwrite.output;

  // `scanimate scan --template` takes this folder as it takes a session.
  const fs::path scan = temp / "scan";
  const RunResult s = RunScanimate("scan --out " + Quote(scan) + " --template " + Quote(out) +
                                   " --triangles 20000 --markers-per-segment 2");
  EXPECT_EQ(s.exit_code, 0) << s.output;
  EXPECT_TRUE(fs::exists(scan / "correspondences.json"));
}

TEST(TrackCommand, ReusesAShapeFile) {
  TempFolder temp("track_cmd");
  const RunResult first = RunScanimate(Track(Session(), temp / "first", "--frames 2"));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_THAT(first.output, HasSubstr("shape fitted from the session"));
  const RunResult second = RunScanimate(
      Track(Session(), temp / "second", "--frames 2 --shape " + Quote(temp / "first/shape.json")));
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_THAT(second.output, HasSubstr("shape read from"));
  const PerformerShape a = ReadPerformerShape(temp / "first/shape.json");
  const PerformerShape b = ReadPerformerShape(temp / "second/shape.json");
  EXPECT_NEAR(a.skeleton.Height(), b.skeleton.Height(), 1e-9);
  EXPECT_EQ(ReadLines(temp / "second/poses.csv").size(), 3u) << "--frames 2";
}

TEST(TrackCommand, TracksFromAChosenSubsetOfCameras) {
  TempFolder temp("track_cmd");
  const RunResult r =
      RunScanimate(Track(Session(), temp / "out", "--frames 2 --cameras cam0,cam2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<std::string> report = ReadLines(temp / "out/report.csv");
  ASSERT_FALSE(report.empty());
  EXPECT_THAT(report.front(), HasSubstr("iou_cam0,iou_cam2,views_used"));
  EXPECT_THAT(report.front(), Not(HasSubstr("iou_cam1")));

  const RunResult unknown = RunScanimate(Track(Session(), temp / "unknown", "--cameras cam0,cam9"));
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_THAT(unknown.output, HasSubstr("--cameras: 'cam9' is not a camera of the session"));
  EXPECT_FALSE(fs::exists(temp / "unknown"));
}

TEST(TrackCommand, RefusesBadInputInOneLineBeforeCreatingAnything) {
  TempFolder temp("track_cmd");
  const fs::path out = temp / "out";
  // `one_line`: libpng itself prints "libpng error: ..." on a damaged PNG.
  auto expect_refused = [&](const std::string& arguments, const std::string& message,
                            bool one_line = true) {
    const RunResult r = RunScanimate(arguments);
    EXPECT_EQ(r.exit_code, 2) << arguments << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(message)) << arguments;
    if (one_line) {
      EXPECT_EQ(MessageLines(r.output), 1) << arguments << "\n" << r.output;
    }
    EXPECT_FALSE(fs::exists(out)) << arguments;
  };
  // A malformed calibration, and one with another camera count, name the file.
  const fs::path bad_calibration = CopyOfSession(temp.path() / "bad");
  std::ofstream(bad_calibration / "calibration.yaml") << "%YAML:1.0\ncameras: [\n";
  expect_refused(Track(bad_calibration, out), "calibration.yaml");
  const fs::path fewer = CopyOfSession(temp.path() / "fewer");
  Calibration calibration = ReadCalibration(fewer / "calibration.yaml");
  calibration.cameras.pop_back();
  WriteCalibration(fewer / "calibration.yaml", calibration);
  expect_refused(Track(fewer, out), "calibration.yaml: 3 camera(s), but the session has 4");
  // Bad output locations and options.
  expect_refused(Track(Session(), "/proc/scanimate_track"), "--out");
  std::ofstream(temp / "a_file") << "x";
  expect_refused(Track(Session(), temp / "a_file"), "--out");
  expect_refused("track " + Quote(Session()), "--out");
  expect_refused(Track(temp / "no_session", out), "no_session: is not a session folder");
  expect_refused(Track(Session(), out, "--shape " + Quote(temp / "none.json")), "none.json");
  expect_refused(Track(Session(), out, "--max-iterations 0"), "--max-iterations");
  expect_refused(Track(Session(), out, "--threads 100000"), "--threads");
  expect_refused(Track(Session(), out, "--rest-pose x"), "'x' is not one of a, t");
  expect_refused(Track(Session(), out, "--config " + Quote(temp / "track.yaml")), "--config");
  // A damaged frame names its file, and the run leaves nothing.
  const fs::path damaged = CopyOfSession(temp.path() / "damaged");
  test_support::RewriteAsFormatOne(damaged);  // one frame, one file
  const SessionReader reader(damaged);
  char name[32];
  std::snprintf(name, sizeof name, "%06lld.png",
                static_cast<long long>(reader.frames(1).back().frame_index));
  const fs::path frame = damaged / "cam1" / "frames" / name;
  fs::resize_file(frame, 100);
  expect_refused(Track(damaged, out), std::string(name) + ": cannot be decoded", false);
}

}  // namespace
}  // namespace scanimate::tracking
