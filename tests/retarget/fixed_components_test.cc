// Components of the target kept at rest (Correspondences::fixed_components,
// version 2 of the correspondences file): a pedestal under a body.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"
#include "testing/temp_folder.h"

namespace scanimate::retarget {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// A body (a tube along x, driven by a chain template) and a pedestal (a
// shorter, wider tube below it, not touching): one mesh, two components.
struct PedestalCase {
  sim::ChainTemplate chain;
  Mesh body;    // the body alone
  Mesh target;  // body then pedestal
  int pedestal_first_vertex = 0;
  int pedestal_first_triangle = 0;
  Correspondences correspondences;  // markers on the body, the pedestal fixed
};

PedestalCase MakePedestalCase() {
  PedestalCase c;
  c.chain = sim::MakeChainTemplate(3, 1.0, 0.1, 6, 12);
  c.body = sim::MakeTubeWithTriangles(0.15, 3.3, 8000);
  Mesh pedestal = sim::MakeTube(0.4, 1.0, 6, 16);
  pedestal.V.col(1).array() -= 1.0;  // below the body
  c.pedestal_first_vertex = static_cast<int>(c.body.V.rows());
  c.pedestal_first_triangle = static_cast<int>(c.body.F.rows());
  c.target.V.resize(c.body.V.rows() + pedestal.V.rows(), 3);
  c.target.V << c.body.V, pedestal.V;
  c.target.F.resize(c.body.F.rows() + pedestal.F.rows(), 3);
  c.target.F << c.body.F, (pedestal.F.array() + c.pedestal_first_vertex).matrix();
  c.correspondences =
      NearestTriangleCorrespondences(c.chain.mesh, c.body, sim::ChainMarkerTriangles(c.chain, 8));
  c.correspondences.fixed_components = {{c.pedestal_first_triangle + 7, "pedestal"}};
  return c;
}

RetargetOptions Options(RetargetMethod method, PositionConstraints constraints) {
  RetargetOptions options;
  options.method = method;
  options.constraints = constraints;
  return options;
}

std::vector<Vertices> Motion(const sim::ChainTemplate& chain) {
  std::vector<Vertices> frames;
  for (const auto& pose : sim::GenerateChainMotion(3, 20, 25.0, 0.9, 11)) {
    Vertices posed = sim::PoseChain(chain, pose);
    posed.rowwise() += Eigen::RowVector3d(0.02, 0.01, -0.03) * static_cast<double>(frames.size());
    frames.push_back(posed);
  }
  return frames;
}

TEST(FixedComponents, StayExactlyAtRestWhileTheBodyMovesAndFastEqualsDirect) {
  const PedestalCase c = MakePedestalCase();
  const std::vector<Vertices> frames = Motion(c.chain);
  const int n = static_cast<int>(c.target.V.rows());
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  for (const auto constraints : {PositionConstraints::kMarkers, PositionConstraints::kNone}) {
    SCOPED_TRACE(constraints == PositionConstraints::kMarkers ? "markers" : "none");
    Retargeter direct(c.target, c.chain.mesh, c.correspondences,
                      Options(RetargetMethod::kDirect, constraints));
    Retargeter fast(c.target, c.chain.mesh, c.correspondences,
                    Options(RetargetMethod::kFast, constraints));
    EXPECT_EQ(direct.setup_summary().fixed_components, 1);
    EXPECT_EQ(direct.setup_summary().fixed_vertices, n - c.pedestal_first_vertex);
    EXPECT_EQ(fast.setup_summary().fixed_components, 1);
    Vertices a, b;
    double body_moved = 0, deviation = 0;
    for (const auto& frame : frames) {
      direct.Deform(frame, &a);
      fast.Deform(frame, &b);
      ASSERT_TRUE(a.allFinite());
      ASSERT_TRUE(b.allFinite());
      // Exactly at rest: not moved by rounding either.
      const auto pedestal_rows = n - c.pedestal_first_vertex;
      EXPECT_TRUE(a.bottomRows(pedestal_rows) == c.target.V.bottomRows(pedestal_rows));
      EXPECT_TRUE(b.bottomRows(pedestal_rows) == c.target.V.bottomRows(pedestal_rows));
      body_moved = std::max(body_moved, (a.topRows(c.pedestal_first_vertex) -
                                         c.target.V.topRows(c.pedestal_first_vertex))
                                            .rowwise()
                                            .norm()
                                            .maxCoeff());
      deviation = std::max(deviation, (a - b).rowwise().norm().maxCoeff());
    }
    EXPECT_GT(body_moved, 0.3);  // the chain swings and drifts: the body follows
    EXPECT_LT(deviation, 1e-5 * diagonal);
  }
}

TEST(FixedComponents, TheBodyMovesAsIfThePedestalWereNotThere) {
  // The pedestal is in neither system and does not count in the body scale:
  // the body's result is that of the body alone.
  const PedestalCase c = MakePedestalCase();
  Correspondences body_only = c.correspondences;
  body_only.fixed_components.clear();
  const auto options = Options(RetargetMethod::kDirect, PositionConstraints::kMarkers);
  Retargeter with(c.target, c.chain.mesh, c.correspondences, options);
  Retargeter without(c.body, c.chain.mesh, body_only, options);
  EXPECT_NEAR(with.setup_summary().body_scale, without.setup_summary().body_scale, 1e-12);
  const double diagonal = BoundingBoxDiagonal(c.body.V);
  for (const auto& frame : Motion(c.chain)) {
    const Vertices a = with.Deform(frame);
    const Vertices b = without.Deform(frame);
    EXPECT_LT((a.topRows(c.pedestal_first_vertex) - b).rowwise().norm().maxCoeff(),
              1e-9 * diagonal);
  }
}

TEST(FixedComponents, BadEntriesAreNamed) {
  const PedestalCase c = MakePedestalCase();
  auto error_of = [&](const Correspondences& bad) {
    try {
      ValidateCorrespondences(bad, c.chain.mesh, c.target, "c.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const int num_triangles = static_cast<int>(c.target.F.rows());
  Correspondences bad = c.correspondences;
  bad.fixed_components = {{num_triangles, "far"}};
  EXPECT_THAT(error_of(bad), AllOf(HasSubstr("c.json"), HasSubstr("fixed_components[0] (\"far\")"),
                                   HasSubstr("target triangle " + std::to_string(num_triangles) +
                                             " out of range")));
  // Without the entry the pedestal has no marker: the message says how to fix it.
  bad.fixed_components.clear();
  EXPECT_THAT(error_of(bad), AllOf(HasSubstr("has no marker"), HasSubstr("fixed_components")));
  // The body is marked: it cannot be fixed as well.
  bad.fixed_components = {{c.pedestal_first_triangle, "pedestal"}, {3, "body"}};
  EXPECT_THAT(error_of(bad), AllOf(HasSubstr("fixed_components[1] (\"body\")"),
                                   HasSubstr("also has a marker (pair 0")));
  // The same component twice, by another of its triangles.
  bad.fixed_components = {{c.pedestal_first_triangle, "pedestal"},
                          {c.pedestal_first_triangle + 20, "again"}};
  EXPECT_THAT(error_of(bad), AllOf(HasSubstr("fixed_components[1] (\"again\")"),
                                   HasSubstr("already fixed by fixed_components[0]")));
  EXPECT_THROW(Retargeter(c.target, c.chain.mesh, bad), InputError);
  EXPECT_NO_THROW(ValidateCorrespondences(c.correspondences, c.chain.mesh, c.target, "c.json"));
}

// A tube standing along y from y0 to y0 + length, centred at (x, z).
Mesh StandingTube(double radius, double length, int rings, int around, double x, double y0,
                  double z) {
  Mesh tube = sim::MakeTube(radius, length, rings, around);
  Vertices V(tube.V.rows(), 3);
  V.col(0) = tube.V.col(1).array() + x;
  V.col(1) = tube.V.col(0).array() + y0;
  V.col(2) = tube.V.col(2).array() + z;
  tube.V = V;
  return tube;
}

void Append(const Mesh& part, Mesh* mesh) {
  const auto n = mesh->V.rows(), f = mesh->F.rows();
  mesh->V.conservativeResize(n + part.V.rows(), 3);
  mesh->V.bottomRows(part.V.rows()) = part.V;
  mesh->F.conservativeResize(f + part.F.rows(), 3);
  mesh->F.bottomRows(part.F.rows()) = (part.F.array() + static_cast<int>(n)).matrix();
}

TEST(ClassifyScanComponents, TellsTheBodyFromAPedestalAFarObjectAFragmentAndABodyPart) {
  // Component order: a pedestal (wide, short, more triangles than the
  // body), the body (1.7 m, the tallest), a box far beside it, a speck on its
  // surface, and an arm touching it.
  Mesh scan;
  Append(StandingTube(0.5, 0.1, 40, 64, 0, -0.12, 0), &scan);      // 0: pedestal, top 2 cm below
  Append(StandingTube(0.15, 1.7, 60, 32, 0, 0, 0), &scan);         // 1: body
  Append(StandingTube(0.1, 0.3, 2, 8, 2.0, 0.5, 0), &scan);        // 2: 1.85 m from the body
  Append(StandingTube(0.002, 0.004, 1, 4, 0.151, 1.0, 0), &scan);  // 3: a speck
  Append(StandingTube(0.05, 0.6, 20, 16, 0.2, 0.8, 0), &scan);     // 4: an arm, 5 mm off
  const auto parts = ClassifyScanComponents(scan);
  ASSERT_EQ(parts.size(), 5u);
  EXPECT_EQ(parts[0].what, "below the feet");
  EXPECT_FALSE(parts[0].body);
  EXPECT_EQ(parts[1].what, "the body");
  EXPECT_TRUE(parts[1].body);
  EXPECT_NEAR(parts[1].height, 1.7, 1e-9);
  EXPECT_EQ(parts[2].what, "apart from the body");
  EXPECT_NEAR(parts[2].distance_to_body, 1.8, 0.1);
  EXPECT_EQ(parts[3].what, "a loose fragment");
  EXPECT_EQ(parts[4].what, "a part of the body");
  EXPECT_TRUE(parts[4].body);
  EXPECT_LT(parts[4].distance_to_body, 0.02);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(parts[k].component, k);
}

TEST(FixedComponents, TheDancingGirlsFragmentStaysAtRestAndFastEqualsDirect) {
  const std::filesystem::path path = SCANIMATE_SHARED_DATA "/scans/DancingGirl.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  // The statue (with its welded base) drives itself through a smooth warp,
  // 40 markers spread over it; its second component (a 12-triangle
  // fragment holding triangle 3350) is fixed.
  const Mesh scan = ReadMesh(path);
  const MeshReport report = CheckMesh(scan);
  ASSERT_EQ(report.num_components, 2);
  const int fragment = report.vertex_component[scan.F(3350, 0)];
  std::vector<int> spread;
  for (int k = 0; k < 41 && spread.size() < 40; ++k) {
    const int t = static_cast<int>((k * scan.F.rows()) / 41);
    if (report.vertex_component[scan.F(t, 0)] != fragment) spread.push_back(t);
  }
  Correspondences c = NearestTriangleCorrespondences(scan, scan, spread);
  c.fixed_components = {{3350, "fragment"}};
  RetargetOptions direct_options, fast_options;
  direct_options.method = RetargetMethod::kDirect;
  fast_options.method = RetargetMethod::kFast;
  Retargeter direct(scan, scan, c, direct_options);
  Retargeter fast(scan, scan, c, fast_options);
  EXPECT_EQ(direct.setup_summary().fixed_components, 1);
  Vertices a, b;
  double deviation = 0, moved = 0;
  for (int k = 0; k <= 10; ++k) {
    const Vertices frame = sim::SmoothWarp(scan.V, k / 10.0);
    direct.Deform(frame, &a);
    fast.Deform(frame, &b);
    for (int v = 0; v < scan.V.rows(); ++v) {
      if (report.vertex_component[v] != fragment) continue;
      EXPECT_TRUE(a.row(v) == scan.V.row(v)) << "vertex " << v;
      EXPECT_TRUE(b.row(v) == scan.V.row(v)) << "vertex " << v;
    }
    deviation = std::max(deviation, (a - b).rowwise().norm().maxCoeff());
    moved = std::max(moved, (a - scan.V).rowwise().norm().maxCoeff());
  }
  EXPECT_GT(moved, 0.01);
  EXPECT_LT(deviation, 1e-5 * BoundingBoxDiagonal(scan.V));
}

class FixedComponentsFileTest : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& text) {
    const auto path = folder_ / "c.json";
    std::ofstream(path) << text;
    return path;
  }
  std::string ErrorOf(const std::string& text) {
    try {
      ReadCorrespondences(Write(text));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  test_support::TempFolder folder_{"fixed_components"};
};

TEST_F(FixedComponentsFileTest, VersionTwoRoundTripsAndVersionOneStillReads) {
  Correspondences c;
  c.pairs = {{1, 2, "a"}, {7, 9, ""}};
  c.fixed_components = {{3350, "fragment"}, {12, ""}};
  const auto path = folder_ / "v2.json";
  WriteCorrespondences(path, c);
  {
    std::ifstream in(path);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_THAT(text, AllOf(HasSubstr("\"version\": 2"), HasSubstr("\"fixed_components\"")));
  }
  const auto back = ReadCorrespondences(path);
  ASSERT_EQ(back.pairs.size(), 2u);
  EXPECT_EQ(back.pairs[1].target_triangle, 9);
  ASSERT_EQ(back.fixed_components.size(), 2u);
  EXPECT_EQ(back.fixed_components[0].target_triangle, 3350);
  EXPECT_EQ(back.fixed_components[0].name, "fragment");
  EXPECT_EQ(back.fixed_components[1].target_triangle, 12);
  EXPECT_EQ(back.fixed_components[1].name, "");

  // Nothing fixed: written as version 1, what older builds read.
  c.fixed_components.clear();
  WriteCorrespondences(path, c);
  {
    std::ifstream in(path);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_THAT(text, HasSubstr("\"version\": 1"));
  }
  const auto v1 =
      ReadCorrespondences(Write(R"({"version": 1, "pairs": [{"template": 3, "target": 17}]})"));
  ASSERT_EQ(v1.pairs.size(), 1u);
  EXPECT_TRUE(v1.fixed_components.empty());
  const auto v2 = ReadCorrespondences(Write(
      R"({"version": 2, "pairs": [{"template": 3, "target": 17}],
          "fixed_components": [{"triangle": 40, "name": "pedestal"}]})"));
  ASSERT_EQ(v2.fixed_components.size(), 1u);
  EXPECT_EQ(v2.fixed_components[0].target_triangle, 40);
  EXPECT_EQ(v2.fixed_components[0].name, "pedestal");
}

TEST_F(FixedComponentsFileTest, MalformedEntriesNameTheFileAndTheEntry) {
  EXPECT_THAT(ErrorOf(R"({"version": 1, "pairs": [], "fixed_components": [{"triangle": 1}]})"),
              AllOf(HasSubstr("c.json"), HasSubstr("\"fixed_components\" needs \"version\": 2")));
  EXPECT_THAT(ErrorOf(R"({"version": 2, "pairs": [], "fixed_components": {"triangle": 1}})"),
              AllOf(HasSubstr("c.json"), HasSubstr("\"fixed_components\" must be an array")));
  EXPECT_THAT(
      ErrorOf(
          R"({"version": 2, "pairs": [], "fixed_components": [{"triangle": 1}, {"name": "base"}]})"),
      AllOf(HasSubstr("c.json: fixed_components[1] (\"base\")"),
            HasSubstr("missing key \"triangle\"")));
  EXPECT_THAT(ErrorOf(R"({"version": 2, "pairs": [], "fixed_components": [{"triangle": -4}]})"),
              AllOf(HasSubstr("fixed_components[0]"), HasSubstr("not a valid triangle index")));
  EXPECT_THAT(ErrorOf(R"({"version": 2, "pairs": [], "fixed_components": [{"triangle": 2.5}]})"),
              AllOf(HasSubstr("fixed_components[0]"), HasSubstr("must be an integer")));
  EXPECT_THAT(ErrorOf(R"({"version": 2, "pairs": [], "fixed_components": [7]})"),
              AllOf(HasSubstr("fixed_components[0]"), HasSubstr("must be an object")));
  EXPECT_THAT(ErrorOf(R"({"version": 3, "pairs": []})"),
              AllOf(HasSubstr("unsupported \"version\" 3"), HasSubstr("versions 1 and 2")));
}

}  // namespace
}  // namespace scanimate::retarget
