#include "scanimate/sim/shapes.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh.h"
#include "scanimate/core/mesh_check.h"

namespace scanimate::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Empty when every undirected edge has exactly two faces and the two use it
// in opposite directions (closed, manifold, consistently oriented);
// otherwise the first problem.
std::string ClosedOrientedProblem(const Triangles& F) {
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) return "triangle " + std::to_string(f) + " repeats a vertex";
      if (++directed[{a, b}] > 1) {
        return "directed edge " + std::to_string(a) + "->" + std::to_string(b) +
               " used twice (orientation flip or non-manifold)";
      }
    }
  }
  for (const auto& [edge, count] : directed) {
    if (directed.find({edge.second, edge.first}) == directed.end()) {
      return "edge " + std::to_string(edge.first) + "-" + std::to_string(edge.second) +
             " has one face (boundary)";
    }
  }
  return "";
}

// Sum of signed tetrahedra against the origin: positive for a closed mesh
// oriented counter-clockwise from outside.
double SignedVolume(const Vertices& V, const Triangles& F) {
  double volume = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

void ExpectClosedSingleComponent(const Mesh& mesh) {
  EXPECT_EQ(ClosedOrientedProblem(mesh.F), "");
  const MeshReport report = CheckMesh(mesh);
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  EXPECT_EQ(report.num_components, 1);
}

// Ring vertices of a MakeTube mesh lie at x = 0 (start ring and start cap
// centre): recovers `around` and `rings` from the mesh alone.
std::pair<int, int> TubeRingsAndAround(const Mesh& tube) {
  int at_start = 0;
  for (Eigen::Index v = 0; v < tube.V.rows(); ++v) {
    if (tube.V(v, 0) == 0.0) ++at_start;
  }
  const int around = at_start - 1;  // minus the cap centre
  const int rings = static_cast<int>((tube.V.rows() - 2) / around) - 1;
  return {rings, around};
}

// Rotation angle (radians) of the polar factor of the warp's Jacobian at p,
// by central differences.
double WarpRotationAngle(const Vertices& reference, const Eigen::Vector3d& p, double t) {
  const double h = 1e-5;
  Vertices probe(7, 3);
  probe.row(0) = p.transpose();
  for (int k = 0; k < 3; ++k) {
    probe.row(1 + 2 * k) = (p + h * Eigen::Vector3d::Unit(k)).transpose();
    probe.row(2 + 2 * k) = (p - h * Eigen::Vector3d::Unit(k)).transpose();
  }
  // SmoothWarp normalises by the mesh's bounds: warp the probe together with
  // the reference mesh so the bounds are the reference's.
  Vertices all(reference.rows() + probe.rows(), 3);
  all << reference, probe;
  const Vertices warped = SmoothWarp(all, t);
  const Eigen::Index base = reference.rows();
  Eigen::Matrix3d jacobian;
  for (int k = 0; k < 3; ++k) {
    jacobian.col(k) =
        (warped.row(base + 1 + 2 * k) - warped.row(base + 2 + 2 * k)).transpose() / (2 * h);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(jacobian, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d rotation = svd.matrixU() * svd.matrixV().transpose();
  return Eigen::AngleAxisd(rotation).angle();
}

Mesh Icosahedron() {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh mesh;
  mesh.V.resize(12, 3);
  mesh.V << -1, g, 0, 1, g, 0, -1, -g, 0, 1, -g, 0, 0, -1, g, 0, 1, g, 0, -1, -g, 0, 1, -g, g, 0,
      -1, g, 0, 1, -g, 0, -1, -g, 0, 1;
  mesh.V.rowwise().normalize();
  mesh.F.resize(20, 3);
  mesh.F << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6,
      7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9,
      8, 1;
  return mesh;
}

// A flat n x n grid of unit squares in z = 0, each split into two triangles
// (counter-clockwise seen from +z).
Mesh FlatGrid(int n) {
  Mesh mesh;
  mesh.V.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) mesh.V.row(i * (n + 1) + j) << j, i, 0.0;
  }
  mesh.F.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.F.row(f++) << a, b, d;
      mesh.F.row(f++) << a, d, c;
    }
  }
  return mesh;
}

// --- Tubes ---

TEST(MakeTubeTest, CountsMatchTheHeader) {
  for (const auto& [rings, around] : std::vector<std::pair<int, int>>{{1, 3}, {4, 8}, {10, 17}}) {
    const Mesh tube = MakeTube(0.5, 2.0, rings, around);
    EXPECT_EQ(tube.V.rows(), (rings + 1) * around + 2);
    EXPECT_EQ(tube.F.rows(), 2 * rings * around + 2 * around);
  }
}

TEST(MakeTubeTest, ClosedManifoldOneComponent) {
  for (const auto& [rings, around] : std::vector<std::pair<int, int>>{{1, 3}, {4, 8}, {10, 17}}) {
    SCOPED_TRACE("rings " + std::to_string(rings) + " around " + std::to_string(around));
    ExpectClosedSingleComponent(MakeTube(0.3, 1.5, rings, around));
  }
}

TEST(MakeTubeTest, OrientedOutwardsWithTheRightVolume) {
  const double radius = 0.4, length = 3.0;
  for (const int around : {6, 16, 64}) {
    const Mesh tube = MakeTube(radius, length, 7, around);
    const double volume = SignedVolume(tube.V, tube.F);
    // The tube is a prism over a regular polygon inscribed in the circle.
    const double polygon_area = 0.5 * around * radius * radius * std::sin(2 * kPi / around);
    EXPECT_GT(volume, 0);
    EXPECT_NEAR(volume, polygon_area * length, 1e-9 * volume);
    const double faceting = 1.0 - std::sin(2 * kPi / around) / (2 * kPi / around);
    EXPECT_NEAR(volume, kPi * radius * radius * length,
                faceting * kPi * radius * radius * length + 1e-12);
  }
}

TEST(MakeTubeTest, SpansTheLengthAtTheRadius) {
  const Mesh tube = MakeTube(0.25, 1.75, 5, 12);
  EXPECT_DOUBLE_EQ(tube.V.col(0).minCoeff(), 0.0);
  EXPECT_DOUBLE_EQ(tube.V.col(0).maxCoeff(), 1.75);
  for (Eigen::Index v = 0; v < 6 * 12; ++v) {
    EXPECT_NEAR(tube.V.row(v).tail<2>().norm(), 0.25, 1e-12);
  }
}

TEST(MakeTubeTest, RejectsBadParameters) {
  EXPECT_THROW(MakeTube(0.0, 1.0, 2, 8), InputError);
  EXPECT_THROW(MakeTube(1.0, -1.0, 2, 8), InputError);
  EXPECT_THROW(MakeTube(1.0, 1.0, 0, 8), InputError);
  EXPECT_THROW(MakeTube(1.0, 1.0, 2, 2), InputError);
}

TEST(MakeTubeWithTrianglesTest, HitsTheTargetWithSquareQuads) {
  struct Case {
    double radius, length;
    int triangles;
  };
  for (const Case& c : std::vector<Case>{{0.1, 1.0, 500},
                                         {0.1, 1.2, 20000},
                                         {0.15, 1.2, 80000},
                                         {0.15, 1.2, 330000},
                                         {1.0, 0.5, 3000},
                                         {0.05, 10.0, 10000}}) {
    SCOPED_TRACE("r " + std::to_string(c.radius) + " L " + std::to_string(c.length) + " T " +
                 std::to_string(c.triangles));
    const Mesh tube = MakeTubeWithTriangles(c.radius, c.length, c.triangles);
    EXPECT_NEAR(static_cast<double>(tube.F.rows()), c.triangles, 0.05 * c.triangles);
    const auto [rings, around] = TubeRingsAndAround(tube);
    ASSERT_GT(around, 2);
    ASSERT_GT(rings, 0);
    EXPECT_EQ(tube.F.rows(), 2 * rings * around + 2 * around);
    const double quad_length = c.length / rings;
    const double quad_width = 2 * kPi * c.radius / around;
    EXPECT_GT(quad_length / quad_width, 0.5);
    EXPECT_LT(quad_length / quad_width, 2.0);
    EXPECT_GT(SignedVolume(tube.V, tube.F), 0);
  }
}

TEST(MakeTubeWithTrianglesTest, LargeTubeIsClosedManifold) {
  ExpectClosedSingleComponent(MakeTubeWithTriangles(0.12, 1.2, 20000));
}

// --- Chain template and poses ---

TEST(ChainTemplateTest, SegmentsJointsAndLabels) {
  const int segments = 4, rings = 3, around = 10;
  const double segment_length = 0.5;
  const ChainTemplate chain = MakeChainTemplate(segments, segment_length, 0.1, rings, around);
  const int tube_vertices = (rings + 1) * around + 2;
  const int tube_triangles = 2 * rings * around + 2 * around;
  EXPECT_EQ(chain.num_segments, segments);
  ASSERT_EQ(chain.mesh.V.rows(), segments * tube_vertices);
  ASSERT_EQ(chain.mesh.F.rows(), segments * tube_triangles);
  ASSERT_EQ(chain.vertex_segment.size(), static_cast<std::size_t>(chain.mesh.V.rows()));
  ASSERT_EQ(chain.triangle_segment.size(), static_cast<std::size_t>(chain.mesh.F.rows()));
  ASSERT_EQ(chain.joints.size(), static_cast<std::size_t>(segments - 1));
  for (int j = 0; j + 1 < segments; ++j) {
    EXPECT_TRUE(chain.joints[j].isApprox(Eigen::Vector3d((j + 1) * segment_length, 0, 0)));
  }
  std::vector<int> per_segment(segments, 0);
  for (Eigen::Index f = 0; f < chain.mesh.F.rows(); ++f) {
    const int s = chain.triangle_segment[f];
    ASSERT_GE(s, 0);
    ASSERT_LT(s, segments);
    ++per_segment[s];
    for (int k = 0; k < 3; ++k) EXPECT_EQ(chain.vertex_segment[chain.mesh.F(f, k)], s);
  }
  for (int s = 0; s < segments; ++s) EXPECT_EQ(per_segment[s], tube_triangles);
  for (Eigen::Index v = 0; v < chain.mesh.V.rows(); ++v) {
    const int s = chain.vertex_segment[v];
    EXPECT_GE(chain.mesh.V(v, 0), s * segment_length - 1e-12);
    EXPECT_LE(chain.mesh.V(v, 0), (s + 1) * segment_length + 1e-12);
  }
  // Each segment is its own closed, outward tube.
  EXPECT_EQ(ClosedOrientedProblem(chain.mesh.F), "");
  const MeshReport report = CheckMesh(chain.mesh);
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  EXPECT_EQ(report.num_components, segments);
  EXPECT_GT(SignedVolume(chain.mesh.V, chain.mesh.F), 0);
}

ChainPose IdentityPose(int segments) {
  ChainPose pose;
  pose.joint_rotations.assign(segments - 1, Eigen::Quaterniond::Identity());
  return pose;
}

TEST(PoseChainTest, IdentityPoseReturnsTheReference) {
  const ChainTemplate chain = MakeChainTemplate(5, 0.4, 0.08, 4, 9);
  const Vertices posed = PoseChain(chain, IdentityPose(5));
  EXPECT_TRUE(posed.isApprox(chain.mesh.V, 1e-15));
  EXPECT_EQ((posed - chain.mesh.V).cwiseAbs().maxCoeff(), 0.0);
}

TEST(PoseChainTest, NinetyDegreeJointMovesTheTip) {
  const int rings = 2, around = 8;
  const ChainTemplate chain = MakeChainTemplate(2, 1.0, 0.1, rings, around);
  const int tube_vertices = (rings + 1) * around + 2;
  // MakeTube puts the start cap centre then the end cap centre after the rings.
  const int tip = tube_vertices + (rings + 1) * around + 1;
  const int joint_centre = (rings + 1) * around + 1;  // segment 0's end centre
  ASSERT_TRUE(chain.mesh.V.row(tip).isApprox(Eigen::RowVector3d(2, 0, 0)));

  ChainPose pose = IdentityPose(2);
  pose.joint_rotations[0] = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ());
  const Vertices posed = PoseChain(chain, pose);
  EXPECT_LT((posed.row(tip) - Eigen::RowVector3d(1, 1, 0)).norm(), 1e-12);
  // Segment 0 does not move.
  EXPECT_LT(
      (posed.topRows(tube_vertices) - chain.mesh.V.topRows(tube_vertices)).cwiseAbs().maxCoeff(),
      1e-15);
  EXPECT_LT((posed.row(joint_centre) - Eigen::RowVector3d(1, 0, 0)).norm(), 1e-12);

  // The root transform moves everything after the joints.
  pose.root_rotation = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY());
  pose.root_translation = Eigen::Vector3d(0.5, -1, 2);
  const Vertices moved = PoseChain(chain, pose);
  const Eigen::Vector3d expected =
      pose.root_rotation * Eigen::Vector3d(1, 1, 0) + pose.root_translation;
  EXPECT_LT((moved.row(tip).transpose() - expected).norm(), 1e-12);
}

TEST(PoseChainTest, ChildJointsCompose) {
  // Three unit segments; joint 0 turns 90 degrees about z, joint 1 another
  // 90: the last segment points back along -x, one unit above.
  const ChainTemplate chain = MakeChainTemplate(3, 1.0, 0.1, 1, 6);
  ChainPose pose = IdentityPose(3);
  pose.joint_rotations[0] = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ());
  pose.joint_rotations[1] = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ());
  const Vertices posed = PoseChain(chain, pose);
  const int tube_vertices = 2 * 6 + 2;
  const int tip = 2 * tube_vertices + 2 * 6 + 1;
  EXPECT_LT((posed.row(tip) - Eigen::RowVector3d(0, 1, 0)).norm(), 1e-12);
}

TEST(PoseChainTest, RejectsWrongJointCount) {
  const ChainTemplate chain = MakeChainTemplate(3, 1.0, 0.1, 1, 6);
  EXPECT_THROW(PoseChain(chain, IdentityPose(2)), InputError);
}

TEST(GenerateChainMotionTest, DeterministicForASeed) {
  const auto a = GenerateChainMotion(6, 50, 30, 0.5, 7);
  const auto b = GenerateChainMotion(6, 50, 30, 0.5, 7);
  const auto c = GenerateChainMotion(6, 50, 30, 0.5, 8);
  ASSERT_EQ(a.size(), 50u);
  ASSERT_EQ(b.size(), 50u);
  double difference_to_other_seed = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].joint_rotations.size(), 5u);
    for (std::size_t j = 0; j < 5; ++j) {
      EXPECT_EQ(a[i].joint_rotations[j].coeffs(), b[i].joint_rotations[j].coeffs());
      difference_to_other_seed += a[i].joint_rotations[j].angularDistance(c[i].joint_rotations[j]);
    }
    EXPECT_EQ(a[i].root_rotation.coeffs(), b[i].root_rotation.coeffs());
    EXPECT_EQ(a[i].root_translation, b[i].root_translation);
  }
  EXPECT_GT(difference_to_other_seed, 1.0);
}

TEST(GenerateChainMotionTest, SmoothAndWithinTheAngleLimit) {
  const double max_angle = 0.6, fps = 30;
  const int frames = 300;  // 10 s: every joint passes several extremes
  const auto motion = GenerateChainMotion(5, frames, fps, max_angle, 42);
  ASSERT_EQ(motion.size(), static_cast<std::size_t>(frames));
  std::vector<double> largest(4, 0.0);
  // The rotation vector's speed is at most max_angle * 2 pi * (wave + axis
  // frequencies), below 2 pi * max_angle per second.
  const double max_step = 2 * kPi * max_angle / fps;
  for (int i = 0; i < frames; ++i) {
    for (int j = 0; j < 4; ++j) {
      const Eigen::Quaterniond& q = motion[i].joint_rotations[j];
      EXPECT_NEAR(q.norm(), 1.0, 1e-12);
      const double angle = Eigen::AngleAxisd(q).angle();
      EXPECT_LE(angle, max_angle + 1e-9);
      largest[j] = std::max(largest[j], angle);
      // The axis stays perpendicular to the chain.
      EXPECT_NEAR(q.vec().x(), 0.0, 1e-12);
      if (i > 0) {
        EXPECT_LE(q.angularDistance(motion[i - 1].joint_rotations[j]), max_step);
      }
      if (i > 1) {
        // Smooth, not just continuous: second differences of the components
        // are far below the first.
        const Eigen::Vector4d second = q.coeffs() - 2 * motion[i - 1].joint_rotations[j].coeffs() +
                                       motion[i - 2].joint_rotations[j].coeffs();
        EXPECT_LE(second.norm(), 0.25 * max_step);
      }
    }
    if (i > 0) {
      EXPECT_LE(motion[i].root_rotation.angularDistance(motion[i - 1].root_rotation), 0.01);
      EXPECT_LE((motion[i].root_translation - motion[i - 1].root_translation).norm(), 0.01);
    }
  }
  for (int j = 0; j < 4; ++j) EXPECT_GT(largest[j], 0.8 * max_angle) << "joint " << j;
}

// --- Loop subdivision ---

TEST(LoopSubdivideTest, CountsAndKeepsOriginalIndicesFirst) {
  const Mesh ico = Icosahedron();
  EXPECT_EQ(LoopSubdivide(ico, 0).F, ico.F);
  for (int levels = 1; levels <= 3; ++levels) {
    const Mesh sub = LoopSubdivide(ico, levels);
    EXPECT_EQ(sub.F.rows(), ico.F.rows() << (2 * levels));
    // Closed genus 0: V - E + F = 2 with E = 3F/2.
    EXPECT_EQ(sub.V.rows(), 2 + sub.F.rows() / 2);
  }
  // One level: each original triangle's first child keeps its first corner.
  const Mesh once = LoopSubdivide(ico, 1);
  for (Eigen::Index f = 0; f < ico.F.rows(); ++f) {
    int originals = 0;
    for (int child = 0; child < 4; ++child) {
      for (int k = 0; k < 3; ++k) originals += once.F(4 * f + child, k) < ico.V.rows();
    }
    EXPECT_EQ(originals, 3);
  }
}

TEST(LoopSubdivideTest, UsesLoopWeightsOnATetrahedron) {
  Mesh tet;
  tet.V.resize(4, 3);
  tet.V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  tet.F.resize(4, 3);
  tet.F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  ASSERT_EQ(ClosedOrientedProblem(tet.F), "");
  const Mesh sub = LoopSubdivide(tet, 1);
  ASSERT_EQ(sub.V.rows(), 4 + 6);
  // Valence 3: beta = 3/16, so v' = (7/16) v + (3/16) * (sum of the others)
  // = (7/16 - 3/16) v since the four vertices sum to zero.
  for (int v = 0; v < 4; ++v) {
    EXPECT_LT((sub.V.row(v) - 0.25 * tet.V.row(v)).norm(), 1e-14);
  }
  // Edge (a, b) with opposite c, d: 3/8 (a + b) + 1/8 (c + d) = 1/4 (a + b).
  for (int e = 4; e < 10; ++e) {
    bool matched = false;
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) {
        matched |= (sub.V.row(e) - 0.25 * (tet.V.row(a) + tet.V.row(b))).norm() < 1e-14;
      }
    }
    EXPECT_TRUE(matched) << "edge vertex " << e;
  }
}

TEST(LoopSubdivideTest, KeepsAClosedManifoldClosed) {
  for (const Mesh& mesh : {Icosahedron(), MakeTube(0.2, 1.0, 3, 7)}) {
    const Mesh sub = LoopSubdivide(mesh, 2);
    ExpectClosedSingleComponent(sub);
    EXPECT_GT(SignedVolume(sub.V, sub.F), 0);
  }
}

TEST(LoopSubdivideTest, ShrinksSlightlyAndConvergesTowardsASphere) {
  const Mesh ico = Icosahedron();
  std::vector<double> volumes, spreads, mean_radii;
  for (int levels = 0; levels <= 4; ++levels) {
    const Mesh sub = LoopSubdivide(ico, levels);
    volumes.push_back(SignedVolume(sub.V, sub.F));
    const Eigen::VectorXd radius = sub.V.rowwise().norm();
    spreads.push_back((radius.maxCoeff() - radius.minCoeff()) / radius.mean());
    mean_radii.push_back(radius.mean());
  }
  const double unit_sphere = 4.0 / 3.0 * kPi;
  // The icosahedron inscribed in the unit sphere has 60.55 % of its volume.
  EXPECT_NEAR(volumes[0], 0.6055 * unit_sphere, 0.001 * unit_sphere);
  // Loop's limit surface lies inside the control net: each level shrinks the
  // shape, the coarse icosahedron's first step most, later ones slightly.
  for (int k = 1; k < 5; ++k) EXPECT_LT(volumes[k], volumes[k - 1]) << "level " << k;
  for (int k = 2; k < 5; ++k) EXPECT_GT(volumes[k], 0.85 * volumes[k - 1]) << "level " << k;
  // Converges: each level changes the volume by well under half the previous
  // change (the rate tends to 1/4), and the shape stops changing.
  for (int k = 2; k < 5; ++k) {
    EXPECT_LT(volumes[k - 1] - volumes[k], 0.3 * (volumes[k - 2] - volumes[k - 1]))
        << "level " << k;
  }
  EXPECT_LT(std::abs(spreads[4] - spreads[3]), 1e-3);
  // Towards a sphere: radii within a few percent of each other, and the
  // volume that of the ball of the mean radius.
  EXPECT_LT(spreads[4], 0.04);
  const double ball = unit_sphere * std::pow(mean_radii[4], 3);
  EXPECT_NEAR(volumes[4], ball, 0.01 * ball);
}

TEST(LoopSubdivideTest, BoundaryRulesKeepAFlatGridFlatAndItsSidesStraight) {
  const int n = 4;
  const Mesh grid = FlatGrid(n);
  EXPECT_NE(ClosedOrientedProblem(grid.F), "");  // it has a boundary
  const Mesh sub = LoopSubdivide(grid, 1);
  EXPECT_EQ(sub.F.rows(), 4 * grid.F.rows());
  EXPECT_EQ(sub.V.col(2).cwiseAbs().maxCoeff(), 0.0);
  // Non-corner vertices on a side stay on it (boundary rule 3/4, 1/8, 1/8);
  // boundary edge midpoints are exact midpoints, so the side stays straight.
  int on_sides = 0;
  for (Eigen::Index v = 0; v < sub.V.rows(); ++v) {
    const bool corner = v < grid.V.rows() && (grid.V(v, 0) == 0 || grid.V(v, 0) == n) &&
                        (grid.V(v, 1) == 0 || grid.V(v, 1) == n);
    if (corner) continue;
    const double x = v < grid.V.rows() ? grid.V(v, 0) : -1;
    if (x == 0 || x == n) {
      EXPECT_EQ(sub.V(v, 0), x) << "vertex " << v;
      ++on_sides;
    }
  }
  EXPECT_EQ(on_sides, 2 * (n - 1));
  // The new boundary vertices along y = 0 are midpoints (j + 1/2, 0).
  std::set<double> bottom;
  for (Eigen::Index v = grid.V.rows(); v < sub.V.rows(); ++v) {
    if (sub.V(v, 1) == 0) bottom.insert(sub.V(v, 0));
  }
  std::set<double> expected;
  for (int j = 0; j < n; ++j) expected.insert(j + 0.5);
  EXPECT_EQ(bottom, expected);
  // Interior vertices of a regular flat grid are in the plane and inside.
  EXPECT_GE(sub.V.col(0).minCoeff(), 0.0);
  EXPECT_LE(sub.V.col(0).maxCoeff(), n);
}

// --- SmoothWarp ---

Mesh VerticalTube() {
  Mesh tube = MakeTube(0.2, 1.7, 40, 24);
  Vertices rotated(tube.V.rows(), 3);
  rotated.col(0) = tube.V.col(1);
  rotated.col(1) = tube.V.col(0);   // along +y
  rotated.col(2) = -tube.V.col(2);  // a proper rotation: orientation kept
  tube.V = rotated;
  return tube;
}

TEST(SmoothWarpTest, IdentityAtZeroAndAtOne) {
  const Mesh tube = VerticalTube();
  EXPECT_EQ((SmoothWarp(tube.V, 0.0) - tube.V).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT((SmoothWarp(tube.V, 1.0) - tube.V).cwiseAbs().maxCoeff(), 1e-12);
  // Continuous in t.
  EXPECT_LT((SmoothWarp(tube.V, 1e-6) - tube.V).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(SmoothWarpTest, BoundedSmoothAndSixtyDegreesAtTheTop) {
  const Mesh tube = VerticalTube();
  const double diagonal = BoundingBoxDiagonal(tube.V);
  for (const double t : {0.1, 0.25, 0.5, 0.75}) {
    const Vertices warped = SmoothWarp(tube.V, t);
    EXPECT_LT((warped - tube.V).rowwise().norm().maxCoeff(), diagonal);
    // The bottom stays, edges keep roughly their length (no tearing).
    for (Eigen::Index f = 0; f < tube.F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int a = tube.F(f, k), b = tube.F(f, (k + 1) % 3);
        const double before = (tube.V.row(a) - tube.V.row(b)).norm();
        const double after = (warped.row(a) - warped.row(b)).norm();
        EXPECT_NEAR(after, before, 0.35 * before);
      }
    }
  }
  // Rotation grows with height: none at the bottom, about 60 degrees at the
  // top at the extreme phases.
  const Eigen::Vector3d bottom(0, 0, 0), middle(0, 0.85, 0), top(0, 1.7, 0);
  for (const double t : {0.25, 0.75}) {
    EXPECT_LT(WarpRotationAngle(tube.V, bottom, t), 0.05);
    const double at_middle = WarpRotationAngle(tube.V, middle, t);
    const double at_top = WarpRotationAngle(tube.V, top, t);
    EXPECT_GT(at_middle, 0.2);
    EXPECT_GT(at_top, at_middle);
    EXPECT_NEAR(at_top * 180 / kPi, 60.0, 6.0);
  }
  // Smooth in space: neighbouring probes rotate alike.
  const double a = WarpRotationAngle(tube.V, Eigen::Vector3d(0.05, 1.0, 0.05), 0.25);
  const double b = WarpRotationAngle(tube.V, Eigen::Vector3d(0.06, 1.01, 0.05), 0.25);
  EXPECT_NEAR(a, b, 0.02);
}

// --- MakeHuman body ---

std::filesystem::path MakeHumanBase() {
  return std::filesystem::path(SCANIMATE_SHARED_DATA "/makehuman/3dobjs/base.obj");
}

TEST(LoadMakeHumanBodyTest, MissingFileThrowsNamingIt) {
  try {
    LoadMakeHumanBody("/nonexistent/base.obj", 0);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/base.obj"), std::string::npos);
  }
}

TEST(LoadMakeHumanBodyTest, BaseMeshAtLevelsZeroAndOne) {
  if (!std::filesystem::exists(MakeHumanBase())) {
    GTEST_SKIP() << "shared data missing: " << MakeHumanBase();
  }
  const Mesh body = LoadMakeHumanBody(MakeHumanBase(), 0);
  EXPECT_EQ(body.V.rows(), 13380);
  EXPECT_EQ(body.F.rows(), 26756);
  const double height = body.V.col(1).maxCoeff() - body.V.col(1).minCoeff();
  EXPECT_GT(height, 1.6);
  EXPECT_LT(height, 1.9);
  ExpectClosedSingleComponent(body);
  EXPECT_GT(SignedVolume(body.V, body.F), 0);

  const Mesh fine = LoadMakeHumanBody(MakeHumanBase(), 1);
  EXPECT_EQ(fine.F.rows(), 107024);
  EXPECT_EQ(fine.V.rows(), 2 + fine.F.rows() / 2);
  const double fine_height = fine.V.col(1).maxCoeff() - fine.V.col(1).minCoeff();
  EXPECT_GT(fine_height, 1.55);
  EXPECT_LT(fine_height, 1.9);
  ExpectClosedSingleComponent(fine);
  const double volume = SignedVolume(body.V, body.F);
  const double fine_volume = SignedVolume(fine.V, fine.F);
  EXPECT_LT(fine_volume, volume);
  EXPECT_GT(fine_volume, 0.9 * volume);
}

}  // namespace
}  // namespace scanimate::sim
