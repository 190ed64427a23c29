#include "scanimate/retarget/retargeter.h"

#include <cmath>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::retarget {
namespace {

using ::testing::HasSubstr;
constexpr double kPi = 3.14159265358979323846;

struct RigidFit {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  double max_residual = 0;
};

// Least-squares rigid map rest -> moved over the given rows (Kabsch).
RigidFit FitRigid(const Vertices& rest, const Vertices& moved, const std::vector<int>& rows) {
  Eigen::Vector3d rest_mean = Eigen::Vector3d::Zero(), moved_mean = Eigen::Vector3d::Zero();
  for (int r : rows) rest_mean += rest.row(r).transpose(), moved_mean += moved.row(r).transpose();
  rest_mean /= rows.size();
  moved_mean /= rows.size();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int r : rows)
    covariance +=
        (moved.row(r).transpose() - moved_mean) * (rest.row(r).transpose() - rest_mean).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) *= -1;
  RigidFit fit;
  fit.rotation = U * svd.matrixV().transpose();
  fit.translation = moved_mean - fit.rotation * rest_mean;
  for (int r : rows) {
    fit.max_residual = std::max(fit.max_residual, (fit.rotation * rest.row(r).transpose() +
                                                   fit.translation - moved.row(r).transpose())
                                                      .norm());
  }
  return fit;
}

std::vector<int> AllRows(const Vertices& V) {
  std::vector<int> rows(V.rows());
  for (int k = 0; k < V.rows(); ++k) rows[k] = k;
  return rows;
}

double AngleDegrees(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180.0 / kPi; }

struct ChainCase {
  sim::ChainTemplate chain;
  Mesh target;
  Correspondences correspondences;
};

ChainCase MakeChainCase(int segments, double target_radius, double target_length,
                        int target_triangles) {
  ChainCase c;
  c.chain = sim::MakeChainTemplate(segments, 1.0, 0.1, 6, 12);
  c.target = sim::MakeTubeWithTriangles(target_radius, target_length, target_triangles);
  c.correspondences =
      NearestTriangleCorrespondences(c.chain.mesh, c.target, sim::ChainMarkerTriangles(c.chain, 8));
  return c;
}

class RetargeterMethodTest : public ::testing::TestWithParam<RetargetMethod> {
 protected:
  RetargetOptions Options() const {
    RetargetOptions options;
    options.method = GetParam();
    return options;
  }
  // Largest vertex error of a result that is exact in exact arithmetic, as a
  // fraction of the diagonal: the fast method may pick its float Poisson
  // correction (chosen by timing), accurate to fast_tolerance.
  double Exact() const {
    return GetParam() == RetargetMethod::kFast ? RetargetOptions().fast_tolerance : 1e-9;
  }
};

TEST_P(RetargeterMethodTest, IdentityPoseReproducesTheTarget) {
  const ChainCase c = MakeChainCase(3, 0.15, 3.5, 6000);
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  const Vertices out = retargeter.Deform(c.chain.mesh.V);
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  EXPECT_LT((out - c.target.V).rowwise().norm().maxCoeff(), Exact() * diagonal);
}

TEST_P(RetargeterMethodTest, RigidMotionOfTheTemplateMovesTheTargetRigidly) {
  const ChainCase c = MakeChainCase(3, 0.15, 3.5, 6000);
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  // A full turn in steps crosses q -> -q: signs must stay consistent.
  for (int step = 0; step <= 12; ++step) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(step * 30.0 * kPi / 180.0, Eigen::Vector3d(0.3, 1.0, 0.5).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d t(0.4 * step, -0.2, 0.1 * step);
    Vertices posed = (c.chain.mesh.V * R.transpose()).rowwise() + t.transpose();
    const Vertices out = retargeter.Deform(posed);
    const RigidFit fit = FitRigid(c.target.V, out, AllRows(out));
    EXPECT_LT(fit.max_residual, 1e-6 * diagonal) << "step " << step;
    EXPECT_LT(AngleDegrees(fit.rotation.transpose() * R), 2e-5) << "step " << step;
  }
}

TEST_P(RetargeterMethodTest, TranslationFollowsTheTemplateScaledByBodySize) {
  const ChainCase c = MakeChainCase(2, 0.2, 4.0, 4000);
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  const double scale = retargeter.setup_summary().body_scale;
  EXPECT_NEAR(scale, BoundingBoxDiagonal(c.target.V) / BoundingBoxDiagonal(c.chain.mesh.V), 1e-12);
  const Eigen::RowVector3d t(0.3, -0.5, 0.25);
  const Vertices out = retargeter.Deform((c.chain.mesh.V.rowwise() + t).eval());
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  EXPECT_LT(((out - c.target.V).rowwise() - scale * t).rowwise().norm().maxCoeff(),
            Exact() * diagonal);

  RetargetOptions fixed = Options();
  fixed.body_scale = 1.0;
  fixed.translation = TranslationMode::kRoot;
  fixed.constraints = PositionConstraints::kNone;  // the root fix is the paper method's
  Retargeter rooted(c.target, c.chain.mesh, c.correspondences, fixed);
  Vertices moved;
  rooted.Deform(c.chain.mesh.V, &moved, Eigen::Vector3d(1, 2, 3));
  EXPECT_LT(
      ((moved - c.target.V).rowwise() - Eigen::RowVector3d(1, 2, 3)).rowwise().norm().maxCoeff(),
      Exact() * diagonal);
  // With position constraints the markers place the body: the root
  // displacement is ignored and the unmoved template leaves the target at rest.
  fixed.constraints = PositionConstraints::kMarkers;
  Retargeter constrained(c.target, c.chain.mesh, c.correspondences, fixed);
  constrained.Deform(c.chain.mesh.V, &moved, Eigen::Vector3d(1, 2, 3));
  EXPECT_LT((moved - c.target.V).rowwise().norm().maxCoeff(), Exact() * diagonal);
}

TEST_P(RetargeterMethodTest, BendingTheTemplateBendsATubeOfAnotherSize) {
  // Template: two segments of 1 m, radius 0.1; target: 2.6 m long, radius 0.16.
  const ChainCase c = MakeChainCase(2, 0.16, 2.6, 12000);
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  sim::ChainPose pose;
  pose.joint_rotations = {Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()))};
  const Vertices out = retargeter.Deform(sim::PoseChain(c.chain, pose));
  std::vector<int> near_end, far_end;
  for (int v = 0; v < c.target.V.rows(); ++v) {
    if (c.target.V(v, 0) < 0.1 * 2.6) near_end.push_back(v);
    if (c.target.V(v, 0) > 0.9 * 2.6) far_end.push_back(v);
  }
  const RigidFit near_fit = FitRigid(c.target.V, out, near_end);
  const RigidFit far_fit = FitRigid(c.target.V, out, far_end);
  EXPECT_LT(AngleDegrees(near_fit.rotation), 2.0);
  EXPECT_NEAR(AngleDegrees(far_fit.rotation), 90.0, 3.0);
  // About the joint's axis, and still a tube: the far end moved rigidly.
  EXPECT_GT(std::abs(Eigen::AngleAxisd(far_fit.rotation).axis().z()), 0.99);
  EXPECT_LT(far_fit.max_residual, 0.02 * 2.6);
}

TEST_P(RetargeterMethodTest, SliversAndZeroAreaTrianglesGiveFiniteOutput) {
  ChainCase c = MakeChainCase(2, 0.16, 2.6, 3000);
  // Collapse a few unmarked target triangles: an edge to a point and a vertex onto an edge.
  std::vector<char> marked(c.target.F.rows(), 0);
  for (const auto& p : c.correspondences.pairs) marked[p.target_triangle] = 1;
  int collapsed = 0;
  for (int t = 100; t < c.target.F.rows() && collapsed < 3; t += 97) {
    if (marked[t]) continue;
    c.target.V.row(c.target.F(t, 1)) = c.target.V.row(c.target.F(t, 0));
    ++collapsed;
  }
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  EXPECT_THAT(retargeter.setup_summary().warnings, HasSubstr("degenerate"));
  sim::ChainPose pose;
  pose.joint_rotations = {Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitY()))};
  const Vertices out = retargeter.Deform(sim::PoseChain(c.chain, pose));
  EXPECT_TRUE(out.allFinite());
}

TEST_P(RetargeterMethodTest, UnreferencedVerticesAndNonManifoldEdgesAreReportedAndFinite) {
  ChainCase c = MakeChainCase(2, 0.16, 2.6, 3000);
  // A fin: a third triangle on the edge of triangle 200, to a new vertex;
  // and one vertex in no triangle at all.
  const int n = static_cast<int>(c.target.V.rows());
  c.target.V.conservativeResize(n + 2, 3);
  c.target.V.row(n) = c.target.V.row(c.target.F(200, 0)) + Eigen::RowVector3d(0, 0, 0.3);
  c.target.V.row(n + 1) = Eigen::RowVector3d(5, 5, 5);
  const int f = static_cast<int>(c.target.F.rows());
  c.target.F.conservativeResize(f + 1, 3);
  c.target.F.row(f) << c.target.F(200, 0), c.target.F(200, 1), n;
  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences, Options());
  EXPECT_THAT(retargeter.setup_summary().warnings, HasSubstr("non-manifold"));
  EXPECT_THAT(retargeter.setup_summary().warnings, HasSubstr("unreferenced"));
  const Eigen::RowVector3d t(0.1, 0.2, 0.3);
  sim::ChainPose pose;
  pose.joint_rotations = {Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitY()))};
  EXPECT_TRUE(retargeter.Deform(sim::PoseChain(c.chain, pose)).allFinite());
  // The lone vertex follows the translation only.
  const Vertices out = retargeter.Deform((c.chain.mesh.V.rowwise() + t).eval());
  const double scale = retargeter.setup_summary().body_scale;
  EXPECT_LT((out.row(n + 1) - (c.target.V.row(n + 1) + scale * t)).norm(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Methods, RetargeterMethodTest,
                         ::testing::Values(RetargetMethod::kDirect, RetargetMethod::kFast),
                         [](const auto& info) {
                           return info.param == RetargetMethod::kDirect ? "Direct" : "Fast";
                         });

// Max over frames of the largest vertex distance between the two methods,
// relative to the target's bounding-box diagonal.
double FastDirectDeviation(const Mesh& target, const Mesh& template_reference,
                           const Correspondences& c, const std::vector<Vertices>& frames,
                           int num_threads = 0) {
  RetargetOptions direct_options, fast_options;
  direct_options.method = RetargetMethod::kDirect;
  fast_options.method = RetargetMethod::kFast;
  fast_options.num_threads = num_threads;
  Retargeter direct(target, template_reference, c, direct_options);
  Retargeter fast(target, template_reference, c, fast_options);
  Vertices a, b;
  double worst = 0;
  for (const auto& frame : frames) {
    direct.Deform(frame, &a);
    fast.Deform(frame, &b);
    EXPECT_TRUE(b.allFinite());
    worst = std::max(worst, (a - b).rowwise().norm().maxCoeff());
  }
  return worst / BoundingBoxDiagonal(target.V);
}

TEST(RetargeterAgreement, FastMatchesDirectOnAGeneratedChainMotion) {
  const ChainCase c = MakeChainCase(5, 0.12, 5.0, 40000);
  std::vector<Vertices> frames;
  for (const auto& pose : sim::GenerateChainMotion(5, 30, 25.0, 0.9, 7))
    frames.push_back(sim::PoseChain(c.chain, pose));
  for (int threads : {1, 2}) {
    EXPECT_LT(FastDirectDeviation(c.target, c.chain.mesh, c.correspondences, frames, threads), 1e-5)
        << threads << " threads";
  }
}

// `count` triangles spread over the mesh, plus one on each connected component.
std::vector<int> SpreadTriangles(const Mesh& mesh, int count) {
  std::vector<int> triangles;
  for (int k = 0; k < count; ++k)
    triangles.push_back(static_cast<int>((k * mesh.F.rows()) / count));
  const MeshReport report = CheckMesh(mesh);
  std::vector<char> seen(report.num_components, 0);
  for (int t : triangles) seen[report.vertex_component[mesh.F(t, 0)]] = 1;
  for (int t = 0; t < mesh.F.rows(); ++t) {
    if (!seen[report.vertex_component[mesh.F(t, 0)]]) {
      seen[report.vertex_component[mesh.F(t, 0)]] = 1;
      triangles.push_back(t);
    }
  }
  return triangles;
}

void ExpectAgreementOnRealMesh(const Mesh& scan) {
  // The scan drives itself through a smooth warp; markers spread over it.
  const auto markers = NearestTriangleCorrespondences(scan, scan, SpreadTriangles(scan, 40));
  std::vector<Vertices> frames;
  for (int k = 0; k <= 20; ++k) frames.push_back(sim::SmoothWarp(scan.V, k / 20.0));
  EXPECT_LT(FastDirectDeviation(scan, scan, markers, frames), 1e-5);
}

TEST(RetargeterAgreement, FastMatchesDirectOnARealScan) {
  const std::filesystem::path path = SCANIMATE_SHARED_DATA "/scans/DancingGirl.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  // Two components (the figure with its welded base, and a 12-triangle
  // fragment): each gets markers from the even spread.
  ExpectAgreementOnRealMesh(ReadMesh(path));
}

TEST(RetargeterAgreement, FastMatchesDirectOnTheMakeHumanBody) {
  const std::filesystem::path path = SCANIMATE_SHARED_DATA "/makehuman/3dobjs/base.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  ExpectAgreementOnRealMesh(sim::LoadMakeHumanBody(path, 1));
}

TEST(Retargeter, RejectsBadInput) {
  const ChainCase c = MakeChainCase(2, 0.16, 2.6, 3000);
  RetargetOptions bad;
  bad.body_scale = -1;
  EXPECT_THROW(Retargeter(c.target, c.chain.mesh, c.correspondences, bad), InputError);
  Correspondences out_of_range = c.correspondences;
  out_of_range.pairs[0].target_triangle = static_cast<int>(c.target.F.rows());
  EXPECT_THROW(Retargeter(c.target, c.chain.mesh, out_of_range), InputError);

  Retargeter retargeter(c.target, c.chain.mesh, c.correspondences);
  try {
    retargeter.Deform(c.chain.mesh.V.topRows(10).eval());
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("posed template has 10 vertices"));
  }
  Vertices nan_pose = c.chain.mesh.V;
  nan_pose(3, 1) = std::nan("");
  EXPECT_THROW(retargeter.Deform(nan_pose), InputError);

  // The root displacement is needed by the paper's method only: position
  // constraints place the body themselves.
  RetargetOptions rooted;
  rooted.translation = TranslationMode::kRoot;
  rooted.constraints = PositionConstraints::kNone;
  Retargeter needs_root(c.target, c.chain.mesh, c.correspondences, rooted);
  EXPECT_THROW(needs_root.Deform(c.chain.mesh.V), InputError);
}

TEST(RetargetOptions, IsValidSaysWhy) {
  RetargetOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.num_threads = -2;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("num_threads"));
}

}  // namespace
}  // namespace scanimate::retarget
