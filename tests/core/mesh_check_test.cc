#include "scanimate/core/mesh_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <stdexcept>

#include "scanimate/core/mesh_io.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A closed tetrahedron: no problems, one component.
Mesh Tetrahedron() {
  Mesh mesh;
  mesh.V.resize(4, 3);
  mesh.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  mesh.F.resize(4, 3);
  mesh.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return mesh;
}

TEST(CheckMeshTest, CleanMeshHasNoProblems) {
  const MeshReport report = CheckMesh(Tetrahedron());
  EXPECT_FALSE(report.HasProblems());
  EXPECT_EQ(report.Summary(), "");
  EXPECT_EQ(report.num_components, 1);
  EXPECT_THAT(report.vertex_component, ElementsAre(0, 0, 0, 0));
  EXPECT_DOUBLE_EQ(report.bounding_box_diagonal, std::sqrt(3.0));
}

TEST(CheckMeshTest, FindsDegenerateTriangles) {
  Mesh mesh = Tetrahedron();
  mesh.V.conservativeResize(6, 3);
  mesh.V.row(4) << 0.5, 0, 0;  // on edge 0-1
  mesh.V.row(5) << 2, 2, 2;
  mesh.F.conservativeResize(7, 3);
  mesh.F.row(4) << 0, 1, 4;  // collinear: zero area
  mesh.F.row(5) << 2, 2, 3;  // repeated index
  mesh.F.row(6) << 1, 2, 5;  // fine
  const MeshReport report = CheckMesh(mesh);
  EXPECT_THAT(report.degenerate_triangles, ElementsAre(4, 5));
  EXPECT_TRUE(report.HasProblems());
  EXPECT_THAT(report.Summary(), HasSubstr("2 degenerate triangles (first: 4, 5)"));
}

TEST(CheckMeshTest, ToleranceIsRelativeToBoundingBox) {
  Mesh mesh = Tetrahedron();
  mesh.V *= 1e-6;  // tiny but well-shaped: not degenerate
  EXPECT_TRUE(CheckMesh(mesh).degenerate_triangles.empty());
  mesh.V(3, 2) = 1e-20;  // flatten the apex: three faces collapse
  EXPECT_EQ(CheckMesh(mesh).degenerate_triangles.size(), 2u);
}

TEST(CheckMeshTest, FindsUnreferencedVertex) {
  Mesh mesh = Tetrahedron();
  mesh.V.conservativeResize(5, 3);
  mesh.V.row(4) << 5, 5, 5;
  const MeshReport report = CheckMesh(mesh);
  EXPECT_THAT(report.unreferenced_vertices, ElementsAre(4));
  EXPECT_EQ(report.num_components, 2);
  EXPECT_THAT(report.vertex_component, ElementsAre(0, 0, 0, 0, 1));
  EXPECT_EQ(report.Summary(), "1 unreferenced vertex (first: 4)");
}

TEST(CheckMeshTest, FindsNonManifoldEdge) {
  Mesh mesh;
  mesh.V.resize(5, 3);
  mesh.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  mesh.F.resize(3, 3);
  mesh.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // three triangles on edge 0-1
  const MeshReport report = CheckMesh(mesh);
  ASSERT_EQ(report.non_manifold_edges.size(), 1u);
  EXPECT_EQ(report.non_manifold_edges[0], std::make_pair(0, 1));
  EXPECT_TRUE(report.degenerate_triangles.empty());
  EXPECT_EQ(report.Summary(), "1 non-manifold edge (first: 0-1)");
}

TEST(CheckMeshTest, CountsComponents) {
  Mesh mesh;
  mesh.V.resize(6, 3);
  mesh.V << 0, 0, 0, 5, 0, 0, 1, 0, 0, 5, 1, 0, 0, 1, 0, 6, 0, 0;
  mesh.F.resize(2, 3);
  mesh.F << 0, 2, 4, 1, 5, 3;  // interleaved vertex numbering
  const MeshReport report = CheckMesh(mesh);
  EXPECT_EQ(report.num_components, 2);
  EXPECT_THAT(report.vertex_component, ElementsAre(0, 1, 0, 1, 0, 1));
  EXPECT_FALSE(report.HasProblems());
}

TEST(CheckMeshTest, SummaryListsAtMostFiveIndices) {
  Mesh mesh;
  mesh.V.resize(10, 3);
  mesh.V.setZero();
  mesh.V.row(0) << 1, 1, 1;
  mesh.F.resize(1, 3);
  mesh.F << 0, 1, 2;
  const MeshReport report = CheckMesh(mesh);
  EXPECT_THAT(report.Summary(), HasSubstr("1 degenerate triangle (first: 0)"));
  EXPECT_THAT(report.Summary(), HasSubstr("7 unreferenced vertices (first: 3, 4, 5, 6, 7, ...)"));
}

TEST(CheckMeshTest, EmptyMesh) {
  const MeshReport report = CheckMesh(Mesh());
  EXPECT_FALSE(report.HasProblems());
  EXPECT_EQ(report.num_components, 0);
  EXPECT_EQ(report.bounding_box_diagonal, 0);
}

TEST(CheckMeshTest, OutOfRangeIndexIsABug) {
  Mesh mesh = Tetrahedron();
  mesh.F(2, 1) = 4;
  EXPECT_THROW(CheckMesh(mesh), std::invalid_argument);
}

TEST(CheckMeshSharedData, DancingGirlIsClosedWithTwoComponents) {
  const fs::path path = fs::path(SCANIMATE_SHARED_DATA) / "scans" / "DancingGirl.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const MeshReport report = CheckMesh(ReadMesh(path));
  EXPECT_TRUE(report.non_manifold_edges.empty()) << report.Summary();
  EXPECT_TRUE(report.unreferenced_vertices.empty()) << report.Summary();
  EXPECT_EQ(report.num_components, 2);
}

TEST(CheckMeshSharedData, MakeHumanBodyIsOneManifoldPiece) {
  const fs::path path = fs::path(SCANIMATE_SHARED_DATA) / "makehuman" / "3dobjs" / "base.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const MeshReport report = CheckMesh(ReadObjGroup(path, "body"));
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  EXPECT_EQ(report.num_components, 1);
}

}  // namespace
}  // namespace scanimate
