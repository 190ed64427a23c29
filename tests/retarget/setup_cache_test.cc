// RetargetOptions::setup_cache: a second start reads what the first set up
// and deforms exactly alike; a file for other inputs, damaged or not a cache
// at all is set up afresh and replaced, never used.
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"
#include "testing/temp_folder.h"

namespace scanimate::retarget {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

struct Inputs {
  sim::ChainTemplate chain;
  Mesh target;
  Correspondences correspondences;
  std::vector<Vertices> frames;
};

Inputs MakeInputs() {
  Inputs in;
  in.chain = sim::MakeChainTemplate(5, 1.0, 0.1, 6, 12);
  in.target = sim::MakeTubeWithTriangles(0.12, 5.0, 20000);
  in.correspondences = NearestTriangleCorrespondences(in.chain.mesh, in.target,
                                                      sim::ChainMarkerTriangles(in.chain, 8));
  for (const auto& pose : sim::GenerateChainMotion(5, 6, 25.0, 0.9, 3))
    in.frames.push_back(sim::PoseChain(in.chain, pose));
  return in;
}

std::vector<Vertices> Deform(Retargeter& retargeter, const std::vector<Vertices>& frames) {
  std::vector<Vertices> out;
  out.reserve(frames.size());
  for (const Vertices& frame : frames) out.push_back(retargeter.Deform(frame));
  return out;
}

double LargestDifference(const std::vector<Vertices>& a, const std::vector<Vertices>& b) {
  double largest = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    largest = std::max(largest, (a[k] - b[k]).cwiseAbs().maxCoeff());
  return largest;
}

TEST(SetupCache, ASecondStartReadsTheCacheAndDeformsAlike) {
  test_support::TempFolder temp("setup_cache");
  const Inputs in = MakeInputs();
  RetargetOptions options;
  options.setup_cache = temp.path() / "setup.cache";

  Retargeter first(in.target, in.chain.mesh, in.correspondences, options);
  const RetargetSetupSummary& set_up = first.setup_summary();
  EXPECT_FALSE(set_up.setup_from_cache);
  EXPECT_THAT(set_up.setup_cache_note, HasSubstr("missing, set up afresh"));
  const std::vector<Vertices> expected = Deform(first, in.frames);

  Retargeter second(in.target, in.chain.mesh, in.correspondences, options);
  const RetargetSetupSummary& read = second.setup_summary();
  ASSERT_TRUE(fs::exists(options.setup_cache)) << set_up.setup_cache_note;
  EXPECT_THAT(set_up.setup_cache_note, HasSubstr("written for the next start"));
  EXPECT_TRUE(read.setup_from_cache) << read.setup_cache_note;
  EXPECT_THAT(read.setup_cache_note, StartsWith("read from "));
  EXPECT_EQ(read.frame_strategy, set_up.frame_strategy);
  EXPECT_EQ(read.frame_threads, set_up.frame_threads);
  EXPECT_EQ(read.harmonic_basis, set_up.harmonic_basis);
  EXPECT_EQ(read.ordering, set_up.ordering);
  // The same strategy, basis and factors: the same frames (to rounding:
  // a double factor the strategy uses is made again).
  EXPECT_LT(LargestDifference(Deform(second, in.frames), expected), 1e-9);
}

TEST(SetupCache, OtherInputsOrADamagedFileAreSetUpAfreshAndReplaced) {
  test_support::TempFolder temp("setup_cache");
  Inputs in = MakeInputs();
  RetargetOptions options;
  options.setup_cache = temp.path() / "setup.cache";
  const fs::path& file = options.setup_cache;
  { const Retargeter writes_the_cache(in.target, in.chain.mesh, in.correspondences, options); }
  const std::uintmax_t size = fs::file_size(file);

  // Each damage, then a start: set up afresh (the note says why), deforming
  // as a start without a cache does (to the float solve's accuracy: the
  // strategy is timed again), and a good file again for the next start.
  const double tolerance = 10 * RetargetOptions().fast_tolerance * 5.0;  // the tube is 5 long
  auto expect_set_up_afresh = [&](const std::string& damage, const std::string& why) {
    SCOPED_TRACE(damage);
    Retargeter reference(in.target, in.chain.mesh, in.correspondences, RetargetOptions());
    const std::vector<Vertices> expected = Deform(reference, in.frames);
    Retargeter retargeter(in.target, in.chain.mesh, in.correspondences, options);
    const RetargetSetupSummary& summary = retargeter.setup_summary();
    EXPECT_FALSE(summary.setup_from_cache);
    EXPECT_THAT(summary.setup_cache_note, HasSubstr(why));
    EXPECT_THAT(summary.setup_cache_note, HasSubstr("set up afresh"));
    EXPECT_LT(LargestDifference(Deform(retargeter, in.frames), expected), tolerance);
    Retargeter next(in.target, in.chain.mesh, in.correspondences, options);
    EXPECT_TRUE(next.setup_summary().setup_from_cache) << next.setup_summary().setup_cache_note;
  };

  fs::resize_file(file, size / 2);
  expect_set_up_afresh("cut in half", "cut short");
  {
    std::fstream bytes(file, std::ios::in | std::ios::out | std::ios::binary);
    bytes.seekp(static_cast<std::streamoff>(size / 3));
    const char flipped = '\x5a';
    bytes.write(&flipped, 1);
  }
  expect_set_up_afresh("a byte changed", "corrupt");
  std::ofstream(file, std::ios::trunc) << "retarget: not a cache\n";
  expect_set_up_afresh("a text file", "corrupt");
  std::ofstream(file, std::ios::app) << "trailing";
  expect_set_up_afresh("bytes after the frame", "corrupt");

  // Another scan (one vertex moved): the file is for other inputs.
  in.target.V(0, 0) += 1e-3;
  expect_set_up_afresh("another scan", "for other inputs");
  // Other options: the same.
  options.constraint_weight = 2.0;
  Retargeter reweighted(in.target, in.chain.mesh, in.correspondences, options);
  EXPECT_THAT(reweighted.setup_summary().setup_cache_note, HasSubstr("for other inputs"));
}

TEST(SetupCache, OnlyTheFastMethodHasOne) {
  RetargetOptions options;
  options.method = RetargetMethod::kDirect;
  options.setup_cache = "setup.cache";
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("setup_cache"));
}

}  // namespace
}  // namespace scanimate::retarget
