// Bad input and interrupted runs, at the library level: bounded messages
// about many problems, empty meshes named as such, pair names in read
// errors, bounded counts, and offline runs that leave nothing behind.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/offline.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"
#include "testing/temp_folder.h"

namespace scanimate::retarget {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

// Every triangle on vertices of its own: a triangle soup, one component each.
Mesh Unwelded(const Mesh& mesh) {
  Mesh soup;
  soup.V.resize(3 * mesh.F.rows(), 3);
  soup.F.resize(mesh.F.rows(), 3);
  for (int t = 0; t < mesh.F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      soup.V.row(3 * t + k) = mesh.V.row(mesh.F(t, k));
      soup.F(t, k) = 3 * t + k;
    }
  }
  return soup;
}

std::string ValidationError(const Correspondences& c, const Mesh& reference, const Mesh& target) {
  try {
    ValidateCorrespondences(c, reference, target, "c.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ManyProblems, ListsTenThenHowManyMoreAndTheLikelyCause) {
  const Mesh tube = sim::MakeTubeWithTriangles(0.1, 1.0, 2000);
  const Mesh soup = Unwelded(tube);
  Correspondences c;
  c.pairs = {{0, 0, "only"}};
  const std::string message = ValidationError(c, tube, soup);
  const int components = static_cast<int>(soup.F.rows());
  EXPECT_THAT(message,
              AllOf(HasSubstr("the target has " + std::to_string(components) + " components"),
                    HasSubstr("unwelded"),
                    HasSubstr("and " + std::to_string(components - 1 - 10) + " more")));
  EXPECT_LT(message.size(), 2000u) << "one line a reader can read";

  // Indices of another mesh: many out of range, said once.
  Correspondences foreign;
  for (int k = 0; k < 500; ++k) foreign.pairs.push_back({k, 100000 + k, ""});
  const std::string foreign_message = ValidationError(foreign, tube, tube);
  EXPECT_THAT(foreign_message, AllOf(HasSubstr("correspondences for another mesh?"),
                                     HasSubstr("and "), HasSubstr(" more")));
  EXPECT_LT(foreign_message.size(), 2000u);
}

TEST(ManyProblems, AnEmptyMeshIsNamedNotBlamedOnThePairs) {
  const Mesh tube = sim::MakeTubeWithTriangles(0.1, 1.0, 2000);
  Correspondences c;
  for (int k = 0; k < 300; ++k) c.pairs.push_back({k, k, ""});
  const Mesh empty;
  const std::string message = ValidationError(c, tube, empty);
  EXPECT_THAT(message, HasSubstr("target mesh has no triangles"));
  EXPECT_LT(message.size(), 200u);
  EXPECT_THAT(ValidationError(c, empty, tube), HasSubstr("template mesh has no triangles"));
}

class CorrespondencesReadTest : public ::testing::Test {
 protected:
  std::string ErrorOf(const std::string& text) {
    const auto path = folder_.path() / "c.json";
    std::ofstream(path) << text;
    try {
      ReadCorrespondences(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  test_support::TempFolder folder_{"correspondences_read"};
};

TEST_F(CorrespondencesReadTest, ErrorsNameThePair) {
  EXPECT_THAT(ErrorOf(R"({"version": 1, "pairs": [{"template": 1, "target": 2},
                       {"name": "left_knee", "template": 3, "target": "x"}]})"),
              AllOf(HasSubstr("pairs[1]"), HasSubstr("left_knee"), HasSubstr("\"target\"")));
  EXPECT_THAT(ErrorOf(R"({"version": 1, "pairs": [{"template": 3, "name": "elbow"}]})"),
              AllOf(HasSubstr("elbow"), HasSubstr("missing key \"target\"")));
}

TEST_F(CorrespondencesReadTest, MoreThanTheMarkerBoundIsRefused) {
  std::string text = R"({"version": 1, "pairs": [)";
  for (std::size_t k = 0; k <= CorrespondencePair::kMaxPairs; ++k)
    text += (k ? ",{\"template\":1,\"target\":1}" : "{\"template\":1,\"target\":1}");
  text += "]}";
  EXPECT_THAT(ErrorOf(text),
              AllOf(HasSubstr(std::to_string(CorrespondencePair::kMaxPairs + 1) + " pairs"),
                    HasSubstr("markers allowed")));
}

TEST_F(CorrespondencesReadTest, AFileFarTooLargeIsRefusedBeforeItIsParsed) {
  const auto path = folder_.path() / "huge.json";
  std::ofstream(path) << "{";
  std::filesystem::resize_file(path, 100ull << 20);  // 100 MB, sparse: no time to write
  try {
    ReadCorrespondences(path);
    ADD_FAILURE() << "a 100 MB file was parsed";
  } catch (const InputError& e) {
    EXPECT_THAT(std::string(e.what()), AllOf(HasSubstr("huge.json"), HasSubstr("100 MB"),
                                             HasSubstr("not a correspondences file?")));
  }
}

TEST(RetargetOptionsBounds, CountsAndScalesAreBounded) {
  RetargetOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.num_threads = 100000;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("num_threads"));
  options.num_threads = RetargetOptions::kMaxThreads;
  EXPECT_TRUE(options.IsValid(&why));
  options.body_scale = 1e300;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("body_scale"));
}

TEST(SuggestLabelledCorrespondences, PairsWithinALabelAndNamesTheLabelsFileOnAMismatch) {
  const Mesh tube = sim::MakeTubeWithTriangles(0.1, 1.0, 2000);
  const Mesh target = sim::MakeTubeWithTriangles(0.12, 1.3, 3000);
  auto halves = [](const Mesh& mesh) {
    std::vector<int> labels(mesh.F.rows());
    for (int t = 0; t < mesh.F.rows(); ++t) labels[t] = t < mesh.F.rows() / 2 ? 0 : 1;
    return labels;
  };
  const std::vector<int> template_labels = halves(tube), target_labels = halves(target);
  const std::vector<int> markers = {10, 500, 1200, 1900};
  const Correspondences c = SuggestLabelledCorrespondences(
      {&tube, &template_labels, "ref.obj", "labels.json"},
      {&target, &target_labels, "scan.ply", "scan labels"}, markers, "out.json");
  ASSERT_EQ(c.pairs.size(), markers.size());
  for (const auto& pair : c.pairs) {
    EXPECT_EQ(template_labels[pair.template_triangle], target_labels[pair.target_triangle]);
    EXPECT_EQ(pair.name, "label " + std::to_string(template_labels[pair.template_triangle]));
  }
  EXPECT_EQ(c.source, "out.json");

  const std::vector<int> short_labels(5, 0);
  try {
    SuggestLabelledCorrespondences({&tube, &short_labels, "ref.obj", "labels.json"},
                                   {&target, &target_labels, "scan.ply", "scan labels"}, markers,
                                   "out.json");
    ADD_FAILURE() << "a label count that differs from the triangles was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(std::string(e.what()),
                AllOf(HasSubstr("labels.json"), HasSubstr("5 labels"), HasSubstr("ref.obj")));
  }
  const std::vector<int> bad_markers = {1, 99999};
  EXPECT_THROW(SuggestLabelledCorrespondences({&tube, &template_labels, "ref.obj", "labels.json"},
                                              {&target, &target_labels, "scan.ply", "scan labels"},
                                              bad_markers, "out.json"),
               InputError);
}

// A generated retarget input (chain, tube, markers, a few frames) on disk.
class OfflineJobTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto chain = sim::MakeChainTemplate(3, 0.3, 0.05, 6, 12);
    const Mesh target = sim::MakeTubeWithTriangles(0.08, 1.0, 2000);
    const auto c =
        NearestTriangleCorrespondences(chain.mesh, target, sim::ChainMarkerTriangles(chain, 4));
    WriteMesh(In("template_reference.obj"), chain.mesh, MeshFormat::kObj);
    WriteMesh(In("target.ply"), target, MeshFormat::kPlyBinary);
    WriteCorrespondences(In("correspondences.json"), c);
    Pc2Writer poses(In("poses.pc2"), static_cast<int>(chain.mesh.V.rows()), 0, 1);
    for (const auto& pose : sim::GenerateChainMotion(3, 4, 25.0, 0.6, 1))
      poses.Append(sim::PoseChain(chain, pose));
    poses.Finish();
    job_.template_reference = In("template_reference.obj");
    job_.template_poses = In("poses.pc2");
    job_.target = In("target.ply");
    job_.correspondences = In("correspondences.json");
    job_.output_folder = folder_.path() / "out";
    job_.show_progress = false;
  }
  fs::path In(const std::string& name) const { return folder_.path() / name; }
  test_support::TempFolder folder_{"offline_job"};
  OfflineRetargetJob job_;
};

TEST_F(OfflineJobTest, AFailedRunLeavesNoOutputFolder) {
  std::ofstream(In("bad.json")) << R"({"version": 1, "pairs": [{"template": 0, "target": 99999}]})";
  job_.correspondences = In("bad.json");
  EXPECT_THROW(RunOfflineRetarget(job_), InputError);
  EXPECT_FALSE(fs::exists(job_.output_folder));

  WriteMesh(In("empty.ply"), Mesh{}, MeshFormat::kPlyBinary);
  job_.correspondences = In("correspondences.json");
  job_.target = In("empty.ply");
  try {
    RunOfflineRetarget(job_);
    ADD_FAILURE() << "an empty target was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), In("empty.ply").string() + ": no triangles");
  }
  EXPECT_FALSE(fs::exists(job_.output_folder));
}

TEST_F(OfflineJobTest, AStopRequestRemovesStagingAndWritesNothing) {
  std::atomic<bool> stop{true};
  job_.stop = &stop;
  EXPECT_THROW(RunOfflineRetarget(job_), OfflineRetargetStopped);
  EXPECT_FALSE(fs::exists(job_.output_folder));
}

TEST_F(OfflineJobTest, StagingOfAProcessThatIsGoneIsRemoved) {
  // A PID that is certainly gone: a child that has exited and been reaped.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  waitpid(child, nullptr, 0);
  const fs::path abandoned = job_.output_folder / (".scanimate-partial-" + std::to_string(child));
  const fs::path alive = job_.output_folder / (".scanimate-partial-" + std::to_string(::getppid()));
  fs::create_directories(abandoned);
  fs::create_directories(alive);
  std::ofstream(abandoned / "000000.ply") << "partial";
  const OfflineRetargetResult result = RunOfflineRetarget(job_);
  EXPECT_EQ(result.frames, 4);
  EXPECT_FALSE(fs::exists(abandoned));
  EXPECT_TRUE(fs::exists(alive)) << "a running process's staging is left alone";
}

}  // namespace
}  // namespace scanimate::retarget
