#include "scanimate/tracking/template_body.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <type_traits>

#include <Eigen/Geometry>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/retargeter.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::tracking {
namespace {

using ::testing::HasSubstr;

int B(Bone bone) { return static_cast<int>(bone); }

const TemplateBody& DefaultBody() {
  static const TemplateBody body{BodyShape(), SegmentGirths()};
  return body;
}

// Rows of each segment's vertices and triangles (they are contiguous).
struct Ranges {
  std::array<int, kNumBones> first_vertex{}, num_vertices{}, first_triangle{}, num_triangles{};
};
Ranges SegmentRanges(const TemplateBody& body) {
  Ranges r;
  r.first_vertex.fill(-1);
  r.first_triangle.fill(-1);
  for (int v = 0; v < body.num_vertices(); ++v) {
    const int b = body.vertex_bone()[v];
    if (r.first_vertex[b] < 0) r.first_vertex[b] = v;
    ++r.num_vertices[b];
  }
  for (int f = 0; f < body.num_triangles(); ++f) {
    const int b = body.triangle_bone()[f];
    if (r.first_triangle[b] < 0) r.first_triangle[b] = f;
    ++r.num_triangles[b];
  }
  return r;
}

PoseVector RandomPose(std::mt19937* rng) {
  PoseVector pose;
  for (int d = 0; d < kNumDofs; ++d) {
    const DofInfo& dof = Dofs()[d];
    const double lower = std::isfinite(dof.lower) ? dof.lower : -std::numbers::pi;
    const double upper = std::isfinite(dof.upper) ? dof.upper : std::numbers::pi;
    pose[d] = std::uniform_real_distribution<double>(lower, upper)(*rng);
  }
  pose.head<3>() = Eigen::Vector3d(0.3, -0.1, 0.7);
  return pose;
}

PoseVector WithDof(PoseVector pose, std::string_view name, double value) {
  for (int d = 0; d < kNumDofs; ++d) {
    if (Dofs()[d].name == name) {
      pose[d] = value;
      return pose;
    }
  }
  ADD_FAILURE() << "no dof " << name;
  return pose;
}

// Signed volume of the triangles [first, first + count) (positive when they
// face outward).
double SignedVolume(const Mesh& mesh, int first, int count) {
  double volume = 0;
  for (int f = first; f < first + count; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// Generalised winding number of the closed triangles [first, first + count)
// about p (1 inside, 0 outside for an outward-facing closed surface).
double WindingNumber(const Mesh& mesh, int first, int count, const Eigen::Vector3d& p) {
  double omega = 0;
  for (int f = first; f < first + count; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose() - p;
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose() - p;
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    omega += 2.0 * std::atan2(a.dot(b.cross(c)),
                              la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la);
  }
  return omega / (4.0 * std::numbers::pi);
}

TEST(TemplateBodyTest, SixteenClosedManifoldOutwardSegments) {
  const TemplateBody& body = DefaultBody();
  const Mesh& mesh = body.zero_pose_mesh();
  EXPECT_EQ(mesh.F.rows(), 2 * 20 * 12 * kNumBones);
  EXPECT_GE(mesh.F.rows(), 5000);
  EXPECT_LE(mesh.F.rows(), 10000);
  EXPECT_EQ(mesh.V.rows(), body.num_vertices());
  ASSERT_EQ(static_cast<int>(body.triangle_bone().size()), mesh.F.rows());

  const MeshReport report = CheckMesh(mesh);
  EXPECT_EQ(report.num_components, kNumBones);
  EXPECT_TRUE(report.non_manifold_edges.empty()) << report.Summary();
  EXPECT_TRUE(report.degenerate_triangles.empty()) << report.Summary();
  EXPECT_FALSE(report.HasProblems()) << report.Summary();

  // Closed and consistently oriented: every directed edge once, and its
  // reverse once.
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) ++directed[{mesh.F(f, k), mesh.F(f, (k + 1) % 3)}];
  }
  int bad_edges = 0;
  for (const auto& [edge, count] : directed) {
    const auto reverse = directed.find({edge.second, edge.first});
    if (count != 1 || reverse == directed.end() || reverse->second != 1) ++bad_edges;
  }
  EXPECT_EQ(bad_edges, 0);

  // One segment per component, one label per segment, all 16 bones.
  const Ranges ranges = SegmentRanges(body);
  std::set<int> labels(body.triangle_bone().begin(), body.triangle_bone().end());
  EXPECT_EQ(static_cast<int>(labels.size()), kNumBones);
  for (int f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(body.vertex_bone()[mesh.F(f, k)], body.triangle_bone()[f]);
  }
  std::set<int> components;
  for (int b = 0; b < kNumBones; ++b) {
    const int component = report.vertex_component[ranges.first_vertex[b]];
    for (int v = ranges.first_vertex[b]; v < ranges.first_vertex[b] + ranges.num_vertices[b]; ++v)
      ASSERT_EQ(report.vertex_component[v], component) << BoneName(b);
    components.insert(component);
    EXPECT_GT(SignedVolume(mesh, ranges.first_triangle[b], ranges.num_triangles[b]), 0)
        << BoneName(b) << " faces inward";
  }
  EXPECT_EQ(static_cast<int>(components.size()), kNumBones);
}

TEST(TemplateBodyTest, ZeroPoseExtentMatchesTheSkeleton) {
  for (double height : {1.75, 1.5}) {
    const BodyShape shape = BodyShape().ScaledToHeight(height);
    const TemplateBody body(shape, SegmentGirths().ScaledGirths(height / 1.75));
    const Vertices& V = body.zero_pose_mesh().V;
    const auto ends = body.skeleton().EndPositions(TPose());
    EXPECT_NEAR(V.col(1).maxCoeff(), shape.Height(), 1e-12) << height;
    EXPECT_NEAR(V.col(1).minCoeff(), 0.0, 0.01) << height;
    EXPECT_GE(V.col(1).minCoeff(), -1e-12) << height;
    EXPECT_NEAR(V.col(0).maxCoeff(), ends[B(Bone::kLeftHand)].x(), 1e-12) << height;
    EXPECT_NEAR(V.col(0).minCoeff(), ends[B(Bone::kRightHand)].x(), 1e-12) << height;
    EXPECT_NEAR(V.col(2).maxCoeff(), shape.foot_length, 1e-12) << height;
    // Both soles on the floor.
    for (Bone foot : {Bone::kLeftFoot, Bone::kRightFoot}) {
      double lowest = 1e9;
      for (int v = 0; v < V.rows(); ++v)
        if (body.vertex_bone()[v] == B(foot)) lowest = std::min(lowest, V(v, 1));
      EXPECT_NEAR(lowest, 0.0, 1e-12) << BoneName(B(foot));
    }
  }
}

TEST(TemplateBodyTest, TorsoWiderThanDeepLimbsTaper) {
  const SegmentGirths g;
  for (Bone torso : {Bone::kPelvis, Bone::kAbdomen, Bone::kChest}) {
    EXPECT_GT(g[torso].near_width, g[torso].near_thickness);
    EXPECT_GT(g[torso].far_width, g[torso].far_thickness);
  }
  for (Bone limb : {Bone::kLeftUpperArm, Bone::kLeftForearm, Bone::kLeftThigh, Bone::kLeftShank}) {
    EXPECT_LT(g[limb].far_width, g[limb].near_width);
    EXPECT_LT(g[limb].far_thickness, g[limb].near_thickness);
  }
  EXPECT_LT(g[Bone::kLeftHand].near_thickness, 0.5 * g[Bone::kLeftHand].near_width);  // flat
  EXPECT_LT(g[Bone::kLeftFoot].far_thickness, g[Bone::kLeftFoot].near_thickness);     // wedge
}

// Each segment overlaps its parent at the joint (the child's end reaches
// into the parent), but no vertex of a segment lies inside a segment that is
// neither its parent nor its child.
TEST(TemplateBodyTest, SegmentsOverlapAtJointsOnly) {
  const TemplateBody& body = DefaultBody();
  const Mesh& mesh = body.zero_pose_mesh();
  const Ranges r = SegmentRanges(body);
  std::array<Eigen::Vector3d, kNumBones> lo, hi;
  for (int b = 0; b < kNumBones; ++b) {
    const auto rows = mesh.V.middleRows(r.first_vertex[b], r.num_vertices[b]);
    lo[b] = rows.colwise().minCoeff().transpose();
    hi[b] = rows.colwise().maxCoeff().transpose();
  }
  // inside[a][b]: vertices of segment a inside segment b.
  std::array<std::array<int, kNumBones>, kNumBones> inside{};
  for (int a = 0; a < kNumBones; ++a) {
    for (int v = r.first_vertex[a]; v < r.first_vertex[a] + r.num_vertices[a]; ++v) {
      const Eigen::Vector3d p = mesh.V.row(v);
      for (int b = 0; b < kNumBones; ++b) {
        if (b == a || (p.array() < lo[b].array()).any() || (p.array() > hi[b].array()).any())
          continue;
        if (WindingNumber(mesh, r.first_triangle[b], r.num_triangles[b], p) > 0.5) ++inside[a][b];
      }
    }
  }
  for (int a = 0; a < kNumBones; ++a) {
    for (int b = a + 1; b < kNumBones; ++b) {
      const bool adjacent = kBoneParent[a] == b || kBoneParent[b] == a;
      const int overlap = inside[a][b] + inside[b][a];
      if (adjacent) {
        EXPECT_GT(overlap, 0) << BoneName(a) << " / " << BoneName(b) << ": gap at the joint";
        const int child = kBoneParent[b] == a ? b : a;
        EXPECT_LT(inside[child][kBoneParent[child]], 0.3 * r.num_vertices[child])
            << BoneName(child) << " mostly inside its parent";
      } else {
        EXPECT_EQ(overlap, 0) << BoneName(a) << " and " << BoneName(b) << " interpenetrate";
      }
    }
  }
}

TEST(TemplateBodyTest, PoseMovesEverySegmentRigidlyWithItsBone) {
  const TemplateBody& body = DefaultBody();
  const Vertices& zero = body.zero_pose_mesh().V;
  const Ranges r = SegmentRanges(body);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 3; ++trial) {
    const PoseVector pose = RandomPose(&rng);
    const Vertices posed = body.Pose(pose);
    ASSERT_EQ(posed.rows(), zero.rows());
    const auto world_from_bone = body.skeleton().WorldFromBone(pose);
    const auto joints0 = body.skeleton().JointPositions(TPose());
    double worst_distance = 0, worst_follow = 0;
    for (int b = 0; b < kNumBones; ++b) {
      const int v0 = r.first_vertex[b], n = r.num_vertices[b];
      for (int i = 0; i < n; i += 7) {
        for (int j = i + 1; j < n; j += 5) {
          const double before = (zero.row(v0 + i) - zero.row(v0 + j)).norm();
          const double after = (posed.row(v0 + i) - posed.row(v0 + j)).norm();
          worst_distance = std::max(worst_distance, std::abs(after - before) / before);
        }
      }
      for (int v = v0; v < v0 + n; ++v) {
        // The bone's transform applied to the vertex's zero-pose offset from
        // the joint (zero pose: bone frames have the world's orientation).
        const Eigen::Vector3d expected =
            world_from_bone[b] * Eigen::Vector3d(zero.row(v).transpose() - joints0[b]);
        worst_follow = std::max(worst_follow, (posed.row(v).transpose() - expected).norm());
      }
    }
    EXPECT_LT(worst_distance, 1e-12);
    EXPECT_LT(worst_follow, 1e-12);

    // The root translation moves everything by itself.
    PoseVector shifted = pose;
    shifted.head<3>() += Eigen::Vector3d(1.0, 0.25, -2.0);
    const Vertices moved = body.Pose(shifted);
    double worst_shift = 0;
    for (int v = 0; v < posed.rows(); ++v)
      worst_shift = std::max(
          worst_shift, (moved.row(v) - posed.row(v) - Eigen::RowVector3d(1.0, 0.25, -2.0)).norm());
    EXPECT_LT(worst_shift, 1e-12);
  }
  // Zero pose: Pose gives the zero-pose mesh.
  EXPECT_LT((body.Pose(TPose()) - zero).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(TemplateBodyTest, APoseMeshIsStillSixteenClosedComponents) {
  const TemplateBody& body = DefaultBody();
  const Mesh a_pose = body.ReferenceMesh(APose());
  EXPECT_EQ(a_pose.F, body.zero_pose_mesh().F);
  const MeshReport report = CheckMesh(a_pose);
  EXPECT_EQ(report.num_components, kNumBones);
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  // The arms did come down: the hand tips are below the shoulders.
  const auto ends = body.skeleton().EndPositions(APose());
  EXPECT_LT(ends[B(Bone::kLeftHand)].y(), 1.0);
  EXPECT_LT(a_pose.V.col(0).maxCoeff(), 0.75);
}

TEST(TemplateBodyTest, ShapeScalesOfOneGiveTheBuiltShape) {
  const TemplateBody& body = DefaultBody();
  std::array<double, kNumBones> ones;
  ones.fill(1.0);
  const auto offsets = body.ScaledBoneOffsets(ones.data(), ones.data());
  for (int b = 0; b < kNumBones; ++b)
    EXPECT_LT((offsets[b] - body.skeleton().offsets()[b]).norm(), 1e-15) << BoneName(b);
  std::mt19937 rng(3);
  const PoseVector pose = RandomPose(&rng);
  Vertices scaled(body.num_vertices(), 3);
  body.PoseScaledVertices(pose.data(), ones.data(), ones.data(), scaled.data());
  EXPECT_LT((scaled - body.Pose(pose)).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(TemplateBodyTest, ShapeScalesStretchBonesAndKeepTheFeetOnTheFloor) {
  const TemplateBody& body = DefaultBody();
  const BodyShape& s = body.skeleton().shape();
  std::array<double, kNumBones> length, girth;
  length.fill(1.0);
  girth.fill(1.0);
  length[B(Bone::kHead)] = 1.1;
  length[B(Bone::kLeftForearm)] = 1.2;
  girth[B(Bone::kChest)] = 1.1;
  length[B(Bone::kLeftThigh)] = length[B(Bone::kRightThigh)] = 1.1;
  girth[B(Bone::kLeftFoot)] = girth[B(Bone::kRightFoot)] = 0.9;
  Vertices scaled(body.num_vertices(), 3);
  body.PoseScaledVertices(TPose().data(), length.data(), girth.data(), scaled.data());
  const Vertices& zero = body.zero_pose_mesh().V;
  // Feet still on the floor; everything above the knees 0.1 thigh higher,
  // less 0.1 ankle height.
  EXPECT_NEAR(scaled.col(1).minCoeff(), 0.0, 1e-12);
  const double rise = 0.1 * s.thigh_length - 0.1 * s.ankle_height;
  EXPECT_NEAR(scaled.col(1).maxCoeff() - zero.col(1).maxCoeff(), rise + 0.1 * s.head_length, 1e-12);
  // Left hand tip: forearm 20 % longer, shoulder 10 % further out.
  EXPECT_NEAR(scaled.col(0).maxCoeff() - zero.col(0).maxCoeff(),
              0.2 * s.forearm_length + 0.1 * s.shoulder_half_width, 1e-12);
  EXPECT_NEAR(scaled.col(0).minCoeff() - zero.col(0).minCoeff(), -0.1 * s.shoulder_half_width,
              1e-12);
}

// Residuals: posed positions of a few vertices of every segment.
constexpr int kProbeVertices = 2 * kNumBones;
std::array<int, kProbeVertices> ProbeVertices(const TemplateBody& body) {
  const Ranges r = SegmentRanges(body);
  std::array<int, kProbeVertices> vertices;
  for (int b = 0; b < kNumBones; ++b) {
    vertices[2 * b] = r.first_vertex[b] + r.num_vertices[b] / 3;
    vertices[2 * b + 1] = r.first_vertex[b] + r.num_vertices[b] - 1;  // the far pole
  }
  return vertices;
}

struct PosedVerticesCost {
  const TemplateBody* body;
  std::array<int, kProbeVertices> vertices;
  template <typename T>
  bool operator()(const T* pose, T* residuals) const {
    std::array<Eigen::Matrix<T, 3, 1>, kNumBones> offsets;
    for (int b = 0; b < kNumBones; ++b) offsets[b] = body->skeleton().offsets()[b].cast<T>();
    std::array<RigidTransform<T>, kNumBones> world_from_bone;
    ComputeWorldFromBone<T>(offsets, pose, &world_from_bone);
    for (int k = 0; k < kProbeVertices; ++k) {
      const Eigen::Matrix<T, 3, 1> x = body->PoseVertex(vertices[k], world_from_bone);
      for (int i = 0; i < 3; ++i) residuals[3 * k + i] = x[i];
    }
    return true;
  }
};

struct ScaledVerticesCost {
  const TemplateBody* body;
  std::array<int, kProbeVertices> vertices;
  template <typename T>
  bool operator()(const T* pose, const T* length, const T* girth, T* residuals) const {
    std::array<RigidTransform<T>, kNumBones> world_from_bone;
    ComputeWorldFromBone<T>(body->ScaledBoneOffsets(length, girth), pose, &world_from_bone);
    for (int k = 0; k < kProbeVertices; ++k) {
      const int v = vertices[k];
      const int bone = body->vertex_bone()[v];
      const Eigen::Matrix<T, 3, 1> x =
          world_from_bone[bone] * body->ScaledBoneFrameVertex(v, length[bone], girth[bone]);
      for (int i = 0; i < 3; ++i) residuals[3 * k + i] = x[i];
    }
    return true;
  }
};

const std::vector<const ceres::Manifold*>* kNoManifolds = nullptr;

TEST(TemplateBodyTest, PoseJacobianMatchesCentralDifferences) {
  const TemplateBody& body = DefaultBody();
  auto* functor = new PosedVerticesCost{&body, ProbeVertices(body)};
  ceres::AutoDiffCostFunction<PosedVerticesCost, 3 * kProbeVertices, kNumDofs> cost(functor);
  ceres::NumericDiffOptions numeric;
  numeric.relative_step_size = 1e-6;
  ceres::GradientChecker checker(&cost, kNoManifolds, numeric);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    const PoseVector pose = RandomPose(&rng);
    const double* parameters[] = {pose.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
    EXPECT_LT(results.maximum_relative_error, 1e-6);
    // The residuals are the posed vertices themselves.
    const Vertices posed = body.Pose(pose);
    for (int k = 0; k < kProbeVertices; ++k) {
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(results.residuals[3 * k + i], posed(functor->vertices[k], i), 1e-14);
    }
  }
}

TEST(TemplateBodyTest, ShapeJacobianMatchesCentralDifferences) {
  const TemplateBody& body = DefaultBody();
  auto* functor = new ScaledVerticesCost{&body, ProbeVertices(body)};
  ceres::AutoDiffCostFunction<ScaledVerticesCost, 3 * kProbeVertices, kNumDofs, kNumBones,
                              kNumBones>
      cost(functor);
  ceres::NumericDiffOptions numeric;
  numeric.relative_step_size = 1e-6;
  ceres::GradientChecker checker(&cost, kNoManifolds, numeric);
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> scale(0.8, 1.2);
  for (int trial = 0; trial < 3; ++trial) {
    const PoseVector pose = RandomPose(&rng);
    std::array<double, kNumBones> length, girth;
    for (double& l : length) l = scale(rng);
    for (double& g : girth) g = scale(rng);
    const double* parameters[] = {pose.data(), length.data(), girth.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(parameters, 1e-6, &results)) << results.error_log;
    EXPECT_LT(results.maximum_relative_error, 1e-6);
    // Every shape parameter moves some probe vertex (nothing is dead).
    for (int block : {1, 2}) {
      for (int b = 0; b < kNumBones; ++b)
        EXPECT_GT(results.jacobians[block].col(b).norm(), 1e-3) << block << " " << BoneName(b);
    }
    // Same values as the whole-mesh function.
    Vertices all(body.num_vertices(), 3);
    body.PoseScaledVertices(pose.data(), length.data(), girth.data(), all.data());
    for (int k = 0; k < kProbeVertices; ++k) {
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(results.residuals[3 * k + i], all(functor->vertices[k], i), 1e-14);
    }
  }
}

// The template as retarget input: the zero-pose template is both the
// template and the target (16 components, so a few markers on each
// segment), and the output follows the posed template.
TEST(TemplateBodyTest, DrivesTheRetargeterWithABentElbow) {
  const TemplateBody& body = DefaultBody();
  const Mesh reference = body.ReferenceMesh(TPose());
  const Ranges r = SegmentRanges(body);
  retarget::Correspondences correspondences;
  constexpr int kMarkersPerSegment = 4;
  for (int b = 0; b < kNumBones; ++b) {
    for (int k = 0; k < kMarkersPerSegment; ++k) {
      const int f =
          r.first_triangle[b] + (r.num_triangles[b] * (2 * k + 1)) / (2 * kMarkersPerSegment);
      correspondences.pairs.push_back({f, f, std::string(BoneName(b))});
    }
  }
  retarget::Retargeter retargeter(reference, reference, correspondences);
  EXPECT_EQ(retargeter.setup_summary().markers, kMarkersPerSegment * kNumBones);

  const PoseVector pose = WithDof(TPose(), "left_elbow_flexion", std::numbers::pi / 3);
  const Vertices posed = body.Pose(pose);
  const Vertices out = retargeter.Deform(posed);
  ASSERT_EQ(out.rows(), reference.V.rows());
  auto worst = [&](Bone bone, const Vertices& expected) {
    double error = 0;
    for (int v = r.first_vertex[B(bone)]; v < r.first_vertex[B(bone)] + r.num_vertices[B(bone)];
         ++v)
      error = std::max(error, (out.row(v) - expected.row(v)).norm());
    return error;
  };
  // The hand moved (by tens of centimetres) and the output hand with it.
  const int tip = r.first_vertex[B(Bone::kLeftHand)] + r.num_vertices[B(Bone::kLeftHand)] - 1;
  EXPECT_GT((posed.row(tip) - reference.V.row(tip)).norm(), 0.2);
  EXPECT_LT(worst(Bone::kLeftHand, posed), 1e-4);
  EXPECT_LT(worst(Bone::kLeftForearm, posed), 1e-4);
  // The rest stayed.
  EXPECT_LT(worst(Bone::kRightHand, reference.V), 1e-4);
  EXPECT_LT(worst(Bone::kChest, reference.V), 1e-4);
}

class TemplateLabelsTest : public ::testing::Test {
 protected:
  std::filesystem::path Write(const std::string& name, const std::string& text) {
    const auto path = folder_ / name;
    std::ofstream(path) << text;
    return path;
  }
  test_support::TempFolder folder_{"template_labels"};
};

TEST_F(TemplateLabelsTest, RoundTrip) {
  const TemplateBody& body = DefaultBody();
  const auto path = folder_ / "labels.json";
  WriteTemplateLabels(path, body);
  EXPECT_EQ(ReadTemplateLabels(path), body.triangle_bone());
  // Another bone order in the file reads as this program's numbering.
  const auto reordered = Write("reordered.json",
                               R"({"version": 1, "bones": ["head", "pelvis"],
                                   "triangle_bone": [1, 0, 0]})");
  EXPECT_EQ(ReadTemplateLabels(reordered),
            (std::vector<int>{B(Bone::kPelvis), B(Bone::kHead), B(Bone::kHead)}));
}

TEST_F(TemplateLabelsTest, BadFilesNameTheFileAndTheFault) {
  using test_support::InputErrorOf;
  const std::pair<std::string, std::string> cases[] = {
      {"{\"version\": 1, \"bones\": [", "malformed JSON"},
      {R"({"bones": ["pelvis"], "triangle_bone": [0]})", "\"version\""},
      {R"({"version": 2, "bones": ["pelvis"], "triangle_bone": [0]})", "\"version\""},
      {R"({"version": 1, "triangle_bone": [0]})", "\"bones\""},
      {R"({"version": 1, "bones": ["pelvis", "tail"], "triangle_bone": [0]})", "\"bones\"[1]"},
      {R"({"version": 1, "bones": ["pelvis", "pelvis"], "triangle_bone": [0]})", "\"bones\"[1]"},
      {R"({"version": 1, "bones": ["left_knee"], "triangle_bone": [0]})", "\"bones\"[0]"},
      {R"({"version": 1, "bones": ["pelvis"], "triangle_bone": [0, 1]})", "\"triangle_bone\"[1]"},
      {R"({"version": 1, "bones": ["pelvis"], "triangle_bone": [0, 0.5]})", "\"triangle_bone\"[1]"},
      {R"({"version": 1, "bones": ["pelvis"]})", "\"triangle_bone\""},
      {R"([1, 2])", "object"},
  };
  int i = 0;
  for (const auto& [text, fault] : cases) {
    const auto path = Write("bad" + std::to_string(i++) + ".json", text);
    const std::string message = InputErrorOf([&] { ReadTemplateLabels(path); });
    EXPECT_THAT(message, HasSubstr(path.string())) << text;
    EXPECT_THAT(message, HasSubstr(fault)) << text;
  }
  const auto missing = folder_ / "missing.json";
  EXPECT_THAT(InputErrorOf([&] { ReadTemplateLabels(missing); }), HasSubstr(missing.string()));
  const auto unwritable = folder_ / "no_such_folder" / "labels.json";
  EXPECT_THAT(InputErrorOf([&] { WriteTemplateLabels(unwritable, DefaultBody()); }),
              HasSubstr(unwritable.string()));
}

TEST(TemplateBodyTest, MarkerTrianglesSpreadOverEverySegment) {
  const TemplateBody body;
  const std::vector<int> markers = TemplateMarkerTriangles(body.triangle_bone(), 6);
  ASSERT_EQ(markers.size(), 6u * kNumBones);
  std::array<std::vector<int>, kNumBones> by_bone;
  for (int t : markers) by_bone[body.triangle_bone()[t]].push_back(t);
  const Mesh& mesh = body.zero_pose_mesh();
  for (int bone = 0; bone < kNumBones; ++bone) {
    ASSERT_EQ(by_bone[bone].size(), 6u) << BoneName(bone);
    // Spread: the picks of a segment are not bunched in one place.
    Eigen::Vector3d lowest = Eigen::Vector3d::Constant(1e9), highest = -lowest;
    for (int t : by_bone[bone]) {
      const Eigen::Vector3d c = mesh.V.row(mesh.F(t, 0)).transpose();
      lowest = lowest.cwiseMin(c);
      highest = highest.cwiseMax(c);
    }
    EXPECT_GT((highest - lowest).maxCoeff(), 0.03) << BoneName(bone);
  }
  EXPECT_THROW(TemplateMarkerTriangles(body.triangle_bone(), 0), InputError);
}

TEST(TemplateBodyTest, OptionsAndGirthsAreValidated) {
  std::string why;
  EXPECT_TRUE(TemplateOptions().IsValid(&why)) << why;
  EXPECT_TRUE(SegmentGirths().IsValid(&why)) << why;
  TemplateOptions options;
  options.rings = 3;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("rings"));
  options = TemplateOptions();
  options.around = 4;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("around"));
  EXPECT_THAT(
      test_support::InputErrorOf([&] { TemplateBody(BodyShape(), SegmentGirths(), options); }),
      HasSubstr("around"));

  SegmentGirths girths;
  girths[Bone::kLeftShank].far_width = -0.01;
  EXPECT_FALSE(girths.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("left_shank far_width"));
  EXPECT_THAT(test_support::InputErrorOf([&] { TemplateBody(BodyShape(), girths); }),
              HasSubstr("left_shank far_width"));
}

TEST(TemplateBodyTest, ResolutionSetsTheTriangleCount) {
  for (const auto& [rings, around] : {std::pair{4, 8}, std::pair{20, 32}}) {
    TemplateOptions options;
    options.rings = rings;
    options.around = around;
    const TemplateBody body(BodyShape(), SegmentGirths(), options);
    EXPECT_EQ(body.num_triangles(), 2 * around * rings * kNumBones);
    EXPECT_EQ(body.num_vertices(), (around * rings + 2) * kNumBones);
    const MeshReport report = CheckMesh(body.zero_pose_mesh());
    EXPECT_EQ(report.num_components, kNumBones);
    EXPECT_FALSE(report.HasProblems()) << report.Summary();
  }
}

static_assert(std::is_nothrow_move_constructible_v<TemplateBody>);
static_assert(!std::is_copy_constructible_v<TemplateBody>);

TEST(TemplateBodyTest, MovesKeepEverything) {
  TemplateBody body;
  const Vertices posed = body.Pose(APose());
  TemplateBody moved(std::move(body));
  EXPECT_EQ(moved.num_triangles(), DefaultBody().num_triangles());
  EXPECT_EQ(moved.triangle_bone(), DefaultBody().triangle_bone());
  EXPECT_EQ(moved.Pose(APose()), posed);
}

}  // namespace
}  // namespace scanimate::tracking
