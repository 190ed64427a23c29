#include "scanimate/sim/people.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::sim {
using tracking::Bone;
using tracking::BoneName;
using tracking::Dofs;
using tracking::FirstDof;
using tracking::JointName;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::NumDofs;
using tracking::PoseVector;
using tracking::Skeleton;

namespace {

constexpr double kPi = std::numbers::pi;

// Empty when every undirected edge has exactly two faces using it in
// opposite directions (closed, manifold, consistently oriented).
std::string ClosedOrientedProblem(const Triangles& F) {
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) return "triangle " + std::to_string(f) + " repeats a vertex";
      if (++directed[{a, b}] > 1) return "directed edge used twice";
    }
  }
  for (const auto& [edge, count] : directed) {
    if (!directed.count({edge.second, edge.first})) return "boundary edge";
  }
  return "";
}

double SignedVolume(const Mesh& mesh) {
  double volume = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// Generalised winding number of a closed mesh at p (1 inside, 0 outside).
double WindingNumber(const Mesh& mesh, const Eigen::Vector3d& p) {
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose() - p;
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose() - p;
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(numerator, denominator);
  }
  return total / (4.0 * kPi);
}

Eigen::Vector3d FaceNormal(const Vertices& V, const Triangles& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a);
}

// Weights well formed: bones in range, at most four, non-negative, sum 1.
void ExpectValidWeights(const Person& person) {
  const SkinWeights& w = person.weights;
  ASSERT_EQ(w.NumVertices(), person.rest_mesh.V.rows());
  ASSERT_EQ(w.weights.rows(), person.rest_mesh.V.rows());
  int bad = 0;
  for (int v = 0; v < w.NumVertices(); ++v) {
    double total = 0;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      if (w.bones(v, k) < 0 || w.bones(v, k) >= kNumBones || w.weights(v, k) < 0) ++bad;
      total += w.weights(v, k);
    }
    if (std::abs(total - 1.0) > 1e-9) ++bad;
  }
  EXPECT_EQ(bad, 0);
}

// The mesh is a single closed, oriented, manifold genus-0 surface without
// degenerate triangles.
void ExpectCleanSurface(const Mesh& mesh) {
  const MeshReport report = CheckMesh(mesh);
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  EXPECT_EQ(report.num_components, 1);
  EXPECT_EQ(ClosedOrientedProblem(mesh.F), "");
  EXPECT_EQ(mesh.V.rows() - mesh.F.rows() / 2, 2) << "Euler characteristic (genus 0)";
  EXPECT_GT(SignedVolume(mesh), 0.0);
}

int DominantBone(const Person& person, int v) { return person.weights.bones(v, 0); }

bool IsTorso(int bone) {
  return bone == static_cast<int>(Bone::kPelvis) || bone == static_cast<int>(Bone::kAbdomen) ||
         bone == static_cast<int>(Bone::kChest);
}

// Width (x extent) of the torso at the height of the spine joint.
double WaistWidth(const Person& person) {
  const Skeleton skeleton(person.shape);
  const double y = skeleton.JointPositions(person.rest_pose)[static_cast<int>(Bone::kAbdomen)].y();
  double lo = 1e9, hi = -1e9;
  for (Eigen::Index v = 0; v < person.rest_mesh.V.rows(); ++v) {
    if (!IsTorso(DominantBone(person, static_cast<int>(v)))) continue;
    if (std::abs(person.rest_mesh.V(v, 1) - y) > 0.02) continue;
    lo = std::min(lo, person.rest_mesh.V(v, 0));
    hi = std::max(hi, person.rest_mesh.V(v, 0));
  }
  return hi - lo;
}

double Height(const Mesh& mesh) { return mesh.V.col(1).maxCoeff() - mesh.V.col(1).minCoeff(); }

// Head height (crown to chin) over the standing height. The chin is the
// lowest point of the face: above the shoulders and well in front of the
// neck.
double HeadFraction(const Person& person) {
  const Skeleton skeleton(person.shape);
  const auto joints = skeleton.JointPositions(person.rest_pose);
  const double shoulder_y = joints[static_cast<int>(Bone::kLeftUpperArm)].y();
  const double height = Height(person.rest_mesh);
  const double front = joints[static_cast<int>(Bone::kHead)].z() + 0.07 * height / 1.75;
  double chin = 1e9;
  for (Eigen::Index v = 0; v < person.rest_mesh.V.rows(); ++v) {
    if (person.rest_mesh.V(v, 1) > shoulder_y + 0.04 * height / 1.75 &&
        person.rest_mesh.V(v, 2) > front && std::abs(person.rest_mesh.V(v, 0)) < 0.05) {
      chin = std::min(chin, person.rest_mesh.V(v, 1));
    }
  }
  return (person.rest_mesh.V.col(1).maxCoeff() - chin) / height;
}

PersonOptions Options(PersonPreset preset, int triangles, std::uint32_t seed = 0,
                      RestPose rest = RestPose::kAPose) {
  PersonOptions options;
  options.preset = preset;
  options.target_triangles = triangles;
  options.seed = seed;
  options.rest_pose = rest;
  return options;
}

TEST(PeopleTest, PresetNamesRoundTrip) {
  for (PersonPreset preset : AllPersonPresets()) {
    EXPECT_EQ(ParsePersonPreset(PersonPresetName(preset)), preset);
  }
  const std::string message = test_support::InputErrorOf([] { ParsePersonPreset("giant"); });
  EXPECT_NE(message.find("giant"), std::string::npos);
  EXPECT_NE(message.find("short_heavy"), std::string::npos);
}

TEST(PeopleTest, OptionsAreValidated) {
  std::string why;
  EXPECT_TRUE(PersonOptions().IsValid(&why)) << why;
  EXPECT_FALSE(Options(PersonPreset::kAverage, 10000).IsValid(&why));
  EXPECT_NE(why.find("target_triangles"), std::string::npos);
  EXPECT_FALSE(Options(PersonPreset::kAverage, 600000).IsValid(&why));
  EXPECT_THROW(GeneratePerson(Options(PersonPreset::kAverage, 1000)), std::invalid_argument);
}

TEST(PeopleTest, EveryPresetIsOneCleanBodyAtBothSizes) {
  std::map<PersonPreset, Person> at_50k;
  for (PersonPreset preset : AllPersonPresets()) {
    for (int triangles : {20000, 50000}) {
      SCOPED_TRACE(std::string(PersonPresetName(preset)) + " " + std::to_string(triangles));
      Person person = GeneratePerson(Options(preset, triangles));
      ExpectCleanSurface(person.rest_mesh);
      ExpectValidWeights(person);
      EXPECT_NEAR(static_cast<double>(person.rest_mesh.F.rows()), triangles, 0.15 * triangles);
      const double height = Height(person.rest_mesh);
      EXPECT_NEAR(height, PersonPresetHeight(preset), 0.02 * PersonPresetHeight(preset));
      EXPECT_NEAR(person.shape.Height(), PersonPresetHeight(preset), 1e-9);
      // Feet on the floor: the lowest point at y = 0, both soles touching.
      EXPECT_EQ(person.rest_mesh.V.col(1).minCoeff(), 0.0);
      for (Bone foot : {Bone::kLeftFoot, Bone::kRightFoot}) {
        double lowest = 1e9;
        for (Eigen::Index v = 0; v < person.rest_mesh.V.rows(); ++v) {
          if (DominantBone(person, static_cast<int>(v)) == static_cast<int>(foot))
            lowest = std::min(lowest, person.rest_mesh.V(v, 1));
        }
        EXPECT_LT(lowest, 0.005);
      }
      // The rest pose's skeleton stands in the mesh: the skeleton's head
      // top within 2 cm of the mesh's top.
      const Skeleton skeleton(person.shape);
      const double head_top =
          skeleton.EndPositions(person.rest_pose)[static_cast<int>(Bone::kHead)].y();
      EXPECT_NEAR(head_top, person.rest_mesh.V.col(1).maxCoeff(), 0.02);
      if (triangles == 50000) at_50k.emplace(preset, std::move(person));
    }
  }
  const Person& average = at_50k.at(PersonPreset::kAverage);
  const Person& slim = at_50k.at(PersonPreset::kTallSlim);
  const Person& heavy = at_50k.at(PersonPreset::kShortHeavy);
  const Person& child = at_50k.at(PersonPreset::kChild);
  // Heights well apart.
  EXPECT_GT(Height(slim.rest_mesh), Height(average.rest_mesh) + 0.1);
  EXPECT_GT(Height(average.rest_mesh), Height(heavy.rest_mesh) + 0.1);
  EXPECT_GT(Height(heavy.rest_mesh), Height(child.rest_mesh) + 0.3);
  // Girth: waist width over height, and volume over height cubed.
  auto waist_ratio = [](const Person& p) { return WaistWidth(p) / Height(p.rest_mesh); };
  auto fullness = [](const Person& p) {
    return SignedVolume(p.rest_mesh) / std::pow(Height(p.rest_mesh), 3);
  };
  EXPECT_GT(waist_ratio(heavy), 1.2 * waist_ratio(average));
  EXPECT_GT(waist_ratio(average), 1.08 * waist_ratio(slim));
  EXPECT_GT(fullness(heavy), 1.4 * fullness(average));
  EXPECT_GT(fullness(average), 1.15 * fullness(slim));
  // Adult head about 1/7.5 of the height, a child's larger.
  EXPECT_NEAR(HeadFraction(average), 1.0 / 7.5, 0.025);
  EXPECT_GT(HeadFraction(child), HeadFraction(average) + 0.025);
}

TEST(PeopleTest, LargeBodyHitsItsTarget) {
  const Person person = GeneratePerson(Options(PersonPreset::kAverage, 300000));
  const MeshReport report = CheckMesh(person.rest_mesh);
  EXPECT_FALSE(report.HasProblems()) << report.Summary();
  EXPECT_EQ(report.num_components, 1);
  EXPECT_NEAR(static_cast<double>(person.rest_mesh.F.rows()), 300000, 0.15 * 300000);
  EXPECT_NEAR(Height(person.rest_mesh), 1.75, 0.02 * 1.75);
  ExpectValidWeights(person);
}

TEST(PeopleTest, TriangleBonesLabelTheBodyPartsWhereTheyAre) {
  const Person person = GeneratePerson(Options(PersonPreset::kAverage, 20000));
  const std::vector<int> bones = TriangleBones(person);
  ASSERT_EQ(bones.size(), static_cast<std::size_t>(person.rest_mesh.F.rows()));
  std::array<int, kNumBones> count{};
  const Skeleton skeleton(person.shape);
  const auto joints = skeleton.JointPositions(person.rest_pose);
  for (std::size_t t = 0; t < bones.size(); ++t) {
    ++count[bones[t]];
    const Eigen::Vector3d centroid = (person.rest_mesh.V.row(person.rest_mesh.F(t, 0)) +
                                      person.rest_mesh.V.row(person.rest_mesh.F(t, 1)) +
                                      person.rest_mesh.V.row(person.rest_mesh.F(t, 2)))
                                         .transpose() /
                                     3.0;
    // Head triangles above the neck joint, left-side limbs at x > 0, feet low.
    const double neck_y = joints[static_cast<int>(Bone::kHead)].y();
    EXPECT_TRUE(bones[t] != static_cast<int>(Bone::kHead) || centroid.y() > neck_y - 0.05) << t;
    EXPECT_TRUE(bones[t] != static_cast<int>(Bone::kLeftHand) || centroid.x() > 0.2) << t;
    EXPECT_TRUE(bones[t] != static_cast<int>(Bone::kRightFoot) || centroid.y() < 0.2) << t;
  }
  for (int bone = 0; bone < kNumBones; ++bone) EXPECT_GT(count[bone], 50) << BoneName(bone);
}

TEST(PeopleTest, AScannedBodyFromAFileIsSkinnedToTheSkeleton) {
  // A generated body stands in for a scan: moved off the origin, as a file would be.
  Mesh scan = GeneratePerson(Options(PersonPreset::kTallSlim, 20000)).rest_mesh;
  scan.V.rowwise() += Eigen::RowVector3d(0.4, 0.2, -0.3);
  const Person person = SkinScannedBody(scan, RestPose::kAPose, "scan.ply");
  EXPECT_NEAR(person.rest_mesh.V.col(1).minCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(person.shape.Height(), 1.90, 0.04);
  for (int v = 0; v < person.weights.NumVertices(); ++v) {
    ASSERT_NEAR(person.weights.weights.row(v).sum(), 1.0, 1e-9);
  }
  // The rest pose reproduces the mesh; bending the left elbow moves the left
  // hand and leaves the feet.
  EXPECT_LT((PosePerson(person, person.rest_pose) - person.rest_mesh.V).cwiseAbs().maxCoeff(),
            1e-9);
  PoseVector bent = person.rest_pose;
  bent[FirstDof(static_cast<int>(Bone::kLeftForearm))] = 1.2;
  const Vertices posed = PosePerson(person, bent);
  double hand_motion = 0, foot_motion = 0;
  for (Eigen::Index v = 0; v < posed.rows(); ++v) {
    const double moved = (posed.row(v) - person.rest_mesh.V.row(v)).norm();
    if (person.rest_mesh.V(v, 1) < 0.3) foot_motion = std::max(foot_motion, moved);
    if (person.weights.WeightOf(static_cast<int>(v), static_cast<int>(Bone::kLeftHand)) > 0.9) {
      hand_motion = std::max(hand_motion, moved);
    }
  }
  EXPECT_GT(hand_motion, 0.15);
  EXPECT_LT(foot_motion, 1e-9);

  Mesh lying = scan;
  lying.V.col(1).swap(lying.V.col(2));
  EXPECT_THROW(SkinScannedBody(lying, RestPose::kAPose, "lying.ply"), InputError);
  Mesh millimetres = scan;
  millimetres.V *= 1000.0;
  const std::string error =
      test_support::InputErrorOf([&] { SkinScannedBody(millimetres, RestPose::kAPose, "mm.ply"); });
  EXPECT_NE(error.find("mm.ply: the body is"), std::string::npos) << error;
}

TEST(PeopleTest, SeedZeroIsDeterministicAndSeedsVary) {
  const Person a = GeneratePerson(Options(PersonPreset::kAverage, 20000));
  const Person b = GeneratePerson(Options(PersonPreset::kAverage, 20000));
  ASSERT_EQ(a.rest_mesh.V.rows(), b.rest_mesh.V.rows());
  EXPECT_EQ(a.rest_mesh.V, b.rest_mesh.V);
  EXPECT_EQ(a.rest_mesh.F, b.rest_mesh.F);
  EXPECT_EQ(a.weights.weights, b.weights.weights);

  const Person s1 = GeneratePerson(Options(PersonPreset::kAverage, 20000, 1));
  const Person s2 = GeneratePerson(Options(PersonPreset::kAverage, 20000, 2));
  for (const Person* p : {&s1, &s2}) {
    ExpectCleanSurface(p->rest_mesh);
    ExpectValidWeights(*p);
    EXPECT_NEAR(Height(p->rest_mesh), 1.75, 0.05 * 1.75);
    EXPECT_NEAR(static_cast<double>(p->rest_mesh.F.rows()), 20000, 0.15 * 20000);
  }
  EXPECT_NE(s1.shape.Height(), s2.shape.Height());
  EXPECT_NE(s1.shape.upper_arm_length / s1.shape.Height(),
            a.shape.upper_arm_length / a.shape.Height());
  EXPECT_GT(std::abs(SignedVolume(s1.rest_mesh) - SignedVolume(s2.rest_mesh)),
            0.01 * SignedVolume(s1.rest_mesh));
}

class PoseTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    person_ = new Person(GeneratePerson(Options(PersonPreset::kAverage, 50000)));
  }
  static void TearDownTestSuite() {
    delete person_;
    person_ = nullptr;
  }
  static Person* person_;
};
Person* PoseTest::person_ = nullptr;

TEST_F(PoseTest, RestPoseGivesTheRestMesh) {
  const Vertices posed = PosePerson(*person_, person_->rest_pose);
  EXPECT_LT((posed - person_->rest_mesh.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(PoseTest, WeightsAreSmoothAndLocal) {
  ExpectValidWeights(*person_);
  // Neighbouring vertices' weights differ little (L1 distance over bones).
  // The largest jumps are at the crotch, where the two thighs meet.
  const Triangles& F = person_->rest_mesh.F;
  std::vector<double> differences;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int u = F(f, k), v = F(f, (k + 1) % 3);
      double difference = 0;
      for (int b = 0; b < kNumBones; ++b) {
        difference += std::abs(person_->weights.WeightOf(u, b) - person_->weights.WeightOf(v, b));
      }
      differences.push_back(difference);
    }
  }
  std::sort(differences.begin(), differences.end());
  EXPECT_LT(differences[differences.size() * 99 / 100], 0.25);
  EXPECT_LT(differences[differences.size() * 999 / 1000], 0.35);
  EXPECT_LT(differences.back(), 0.6);
  // No leg vertex follows an arm and vice versa.
  for (int v = 0; v < person_->weights.NumVertices(); ++v) {
    const double y = person_->rest_mesh.V(v, 1);
    if (y > 0.6) continue;  // below mid-thigh: legs only
    for (Bone arm : {Bone::kLeftUpperArm, Bone::kLeftForearm, Bone::kLeftHand, Bone::kRightUpperArm,
                     Bone::kRightForearm, Bone::kRightHand}) {
      ASSERT_EQ(person_->weights.WeightOf(v, static_cast<int>(arm)), 0.0) << v;
    }
  }
}

TEST_F(PoseTest, ElbowBendMovesTheHandRigidlyAndLeavesTheLegs) {
  const Person& person = *person_;
  PoseVector pose = person.rest_pose;
  const int forearm = static_cast<int>(Bone::kLeftForearm);
  pose[FirstDof(forearm)] += kPi / 2;  // left elbow flexion 90 degrees
  const Vertices posed = PosePerson(person, pose);

  // Expected motion of everything beyond the elbow: a rotation by 90
  // degrees about the flexion axis through the elbow joint.
  const Skeleton skeleton(person.shape);
  const auto rest_frames = skeleton.WorldFromBone(person.rest_pose);
  const Eigen::Vector3d elbow = rest_frames[forearm].translation;
  const Eigen::Vector3d axis =
      rest_frames[static_cast<int>(Bone::kLeftUpperArm)].rotation * Dofs()[FirstDof(forearm)].axis;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(kPi / 2, axis.normalized()).toRotationMatrix();

  int hand_vertices = 0, leg_vertices = 0;
  double max_hand_error = 0, max_leg_motion = 0, max_hand_motion = 0;
  for (Eigen::Index v = 0; v < posed.rows(); ++v) {
    const Eigen::Vector3d x = person.rest_mesh.V.row(v);
    const Eigen::Vector3d y = posed.row(v);
    const double distal =
        person.weights.WeightOf(static_cast<int>(v), forearm) +
        person.weights.WeightOf(static_cast<int>(v), static_cast<int>(Bone::kLeftHand));
    if (person.weights.WeightOf(static_cast<int>(v), static_cast<int>(Bone::kLeftHand)) > 0.5 &&
        distal > 1.0 - 1e-12) {
      ++hand_vertices;
      max_hand_error = std::max(max_hand_error, (y - (elbow + R * (x - elbow))).norm());
      max_hand_motion = std::max(max_hand_motion, (y - x).norm());
    }
    if (x.y() < 0.7) {  // the legs
      ++leg_vertices;
      max_leg_motion = std::max(max_leg_motion, (y - x).norm());
    }
  }
  EXPECT_GT(hand_vertices, 200);
  EXPECT_GT(leg_vertices, 5000);
  EXPECT_LT(max_hand_error, 1e-9);
  EXPECT_GT(max_hand_motion, 0.3);  // the hand swings by about its distance to the elbow
  EXPECT_LT(max_leg_motion, 1e-12);
}

// Fraction of triangles whose posed normal turns against their bone's
// rotation of the rest normal, and the number of degenerate posed ones.
std::pair<double, int> FlippedFraction(const Person& person, const PoseVector& pose) {
  const Vertices posed = PosePerson(person, pose);
  const auto skinning = SkinningTransforms(person, pose);
  const Triangles& F = person.rest_mesh.F;
  int flipped = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    std::array<double, kNumBones> total{};
    for (int k = 0; k < 3; ++k)
      for (int b = 0; b < kNumBones; ++b) total[b] += person.weights.WeightOf(F(f, k), b);
    const int bone = static_cast<int>(std::max_element(total.begin(), total.end()) - total.begin());
    const Eigen::Vector3d expected = skinning[bone].rotation * FaceNormal(person.rest_mesh.V, F, f);
    if (FaceNormal(posed, F, f).dot(expected) <= 0) ++flipped;
  }
  Mesh posed_mesh{posed, F};
  const int degenerate = static_cast<int>(CheckMesh(posed_mesh).degenerate_triangles.size());
  return {static_cast<double>(flipped) / F.rows(), degenerate};
}

TEST_F(PoseTest, ModeratePosesKeepTheSurfaceUnfolded) {
  const Person& person = *person_;
  auto dof = [](std::string_view name) {
    for (int d = 0; d < kNumDofs; ++d)
      if (Dofs()[d].name == name) return d;
    ADD_FAILURE() << name;
    return 0;
  };
  PoseVector raise = person.rest_pose;  // arms up and forward, elbows bent
  raise[dof("left_shoulder_abduction")] += 0.6;
  raise[dof("left_shoulder_flexion")] += 0.7;
  raise[dof("left_elbow_flexion")] += 1.0;
  raise[dof("right_shoulder_abduction")] -= 0.3;
  raise[dof("right_elbow_flexion")] += 1.3;
  raise[dof("spine_flexion")] += 0.25;
  PoseVector stride = person.rest_pose;  // a walking stride
  stride[dof("left_hip_flexion")] += 0.5;
  stride[dof("left_knee_flexion")] += 0.8;
  stride[dof("right_hip_flexion")] -= 0.25;
  stride[dof("neck_twist")] += 0.5;
  stride[dof("chest_twist")] += 0.3;
  for (const PoseVector& pose : {raise, stride}) {
    const auto [fraction, degenerate] = FlippedFraction(person, pose);
    EXPECT_LT(fraction, 0.005);
    EXPECT_LT(degenerate, 10);
  }
}

TEST(PeopleTest, TPoseRestHasTheHandsAtShoulderHeight) {
  const Person a = GeneratePerson(Options(PersonPreset::kAverage, 20000, 0, RestPose::kAPose));
  const Person t = GeneratePerson(Options(PersonPreset::kAverage, 20000, 0, RestPose::kTPose));
  ExpectCleanSurface(t.rest_mesh);
  auto hand_height = [](const Person& p) {
    double sum = 0;
    int count = 0;
    for (int v = 0; v < p.weights.NumVertices(); ++v) {
      if (p.weights.WeightOf(v, static_cast<int>(Bone::kLeftHand)) > 0.9) {
        sum += p.rest_mesh.V(v, 1);
        ++count;
      }
    }
    EXPECT_GT(count, 50);
    return sum / std::max(count, 1);
  };
  const Skeleton skeleton(t.shape);
  const double shoulder_y =
      skeleton.JointPositions(t.rest_pose)[static_cast<int>(Bone::kLeftUpperArm)].y();
  EXPECT_NEAR(hand_height(t), shoulder_y, 0.05);
  // 45 degrees down: the hand's centre drops by about sin(45) times its
  // distance from the shoulder (upper arm + forearm + half the hand).
  const double reach =
      t.shape.upper_arm_length + t.shape.forearm_length + 0.4 * t.shape.hand_length;
  EXPECT_NEAR(hand_height(t) - hand_height(a), std::sin(kPi / 4) * reach, 0.06);
  // T-pose is wider than A-pose.
  EXPECT_GT(t.rest_mesh.V.col(0).maxCoeff(), a.rest_mesh.V.col(0).maxCoeff() + 0.15);
}

// --- MakeHuman -----------------------------------------------------------

std::filesystem::path MakeHumanDir() {
  return std::filesystem::path(SCANIMATE_SHARED_DATA) / "makehuman";
}

bool HaveMakeHuman() { return std::filesystem::exists(MakeHumanDir() / "3dobjs" / "base.obj"); }

TEST(MakeHumanPersonTest, RecipesGiveDifferentCleanBodies) {
  if (!HaveMakeHuman()) GTEST_SKIP() << "no MakeHuman data at " << MakeHumanDir();
  const auto recipes = MakeHumanRecipes();
  ASSERT_GE(recipes.size(), 3u);
  std::vector<Person> people;
  for (const MakeHumanRecipe& recipe : recipes) {
    SCOPED_TRACE(recipe.name);
    people.push_back(BakeMakeHumanPerson(MakeHumanDir(), recipe, 0));
    const Person& person = people.back();
    EXPECT_EQ(person.name, recipe.name);
    ExpectCleanSurface(person.rest_mesh);
    ExpectValidWeights(person);
    EXPECT_EQ(person.rest_mesh.V.col(1).minCoeff(), 0.0);
    EXPECT_GT(Height(person.rest_mesh), 1.4);
    EXPECT_LT(Height(person.rest_mesh), 2.1);
    // The fitted skeleton's height matches the body's within 3 %.
    EXPECT_NEAR(person.shape.Height(), Height(person.rest_mesh), 0.03 * Height(person.rest_mesh));
    // Every joint of the fitted skeleton lies inside the body.
    const Skeleton skeleton(person.shape);
    const auto joints = skeleton.JointPositions(person.rest_pose);
    for (int bone = 0; bone < kNumBones; ++bone) {
      EXPECT_GT(WindingNumber(person.rest_mesh, joints[bone]), 0.5) << JointName(bone);
    }
    // The arms hang in an A-pose, 40 to 60 degrees below horizontal.
    const Eigen::Vector3d arm = joints[static_cast<int>(Bone::kLeftForearm)] -
                                joints[static_cast<int>(Bone::kLeftUpperArm)];
    const double down = std::atan2(-arm.y(), arm.x()) * 180 / kPi;
    EXPECT_GT(down, 40);
    EXPECT_LT(down, 60);
  }
  for (std::size_t i = 0; i < people.size(); ++i) {
    for (std::size_t j = i + 1; j < people.size(); ++j) {
      const double hi = Height(people[i].rest_mesh), hj = Height(people[j].rest_mesh);
      const double vi = SignedVolume(people[i].rest_mesh), vj = SignedVolume(people[j].rest_mesh);
      EXPECT_GT(std::abs(hi - hj), 0.08) << people[i].name << " vs " << people[j].name;
      EXPECT_GT(std::abs(vi - vj), 0.1 * std::max(vi, vj))
          << people[i].name << " vs " << people[j].name;
    }
  }
}

TEST(MakeHumanPersonTest, PosesPlausiblyAndSubdividesWithWeights) {
  if (!HaveMakeHuman()) GTEST_SKIP() << "no MakeHuman data at " << MakeHumanDir();
  const Person person = BakeMakeHumanPerson(MakeHumanDir(), MakeHumanRecipes()[0], 1);
  EXPECT_NEAR(static_cast<double>(person.rest_mesh.F.rows()), 4 * 26756, 1);
  ExpectCleanSurface(person.rest_mesh);
  ExpectValidWeights(person);
  EXPECT_LT((PosePerson(person, person.rest_pose) - person.rest_mesh.V).cwiseAbs().maxCoeff(),
            1e-12);

  // The left arm straight out to the side (as in the T-pose): the hand
  // comes up to about shoulder height, the legs stay.
  PoseVector pose = person.rest_pose;
  const int upper = static_cast<int>(Bone::kLeftUpperArm);
  for (Bone bone : {Bone::kLeftUpperArm, Bone::kLeftForearm, Bone::kLeftHand}) {
    const int b = static_cast<int>(bone);
    for (int d = FirstDof(b); d < FirstDof(b) + NumDofs(b); ++d) pose[d] = 0.0;
  }
  const Vertices posed = PosePerson(person, pose);
  const Skeleton skeleton(person.shape);
  const double shoulder_y = skeleton.JointPositions(pose)[upper].y();
  double hand_y = 0, leg_motion = 0;
  int hand_count = 0;
  for (int v = 0; v < person.weights.NumVertices(); ++v) {
    if (person.weights.WeightOf(v, static_cast<int>(Bone::kLeftHand)) > 0.95) {
      hand_y += posed(v, 1);
      ++hand_count;
    }
    if (person.rest_mesh.V(v, 1) < 0.5) {
      leg_motion = std::max(leg_motion, (posed.row(v) - person.rest_mesh.V.row(v)).norm());
    }
  }
  ASSERT_GT(hand_count, 100);
  EXPECT_NEAR(hand_y / hand_count, shoulder_y, 0.08);
  EXPECT_LT(leg_motion, 1e-12);
  const auto [fraction, degenerate] = FlippedFraction(person, pose);
  EXPECT_LT(fraction, 0.005);
  EXPECT_EQ(degenerate, 0);
}

TEST(MakeHumanPersonTest, ReportsMissingFilesAndBadTargetLines) {
  const std::string missing = test_support::InputErrorOf(
      [] { BakeMakeHumanPerson("/nonexistent/makehuman", MakeHumanRecipes()[0], 0); });
  EXPECT_NE(missing.find("base.obj"), std::string::npos) << missing;
  EXPECT_THROW(MakeHumanRecipeByName("nobody"), InputError);

  if (!HaveMakeHuman()) GTEST_SKIP() << "no MakeHuman data at " << MakeHumanDir();
  // A folder with the real base mesh and rigs but a broken target.
  test_support::TempFolder folder("makehuman_person");
  std::filesystem::create_directory_symlink(MakeHumanDir() / "3dobjs", folder / "3dobjs");
  std::filesystem::create_directory_symlink(MakeHumanDir() / "rigs", folder / "rigs");
  std::filesystem::create_directories(folder / "targets");
  {
    std::ofstream out(folder / "targets" / "bad.target");
    out << "# comment\n12 0.1 0.2 0.3\n13 0.1 zero 0.3\n";
  }
  {
    std::ofstream out(folder / "targets" / "range.target");
    out << "99999999 0 0 0\n";
  }
  const std::string bad = test_support::InputErrorOf([&] {
    BakeMakeHumanPerson(folder.path(), {"bad", {{"bad.target", 1.0}}}, 0);
  });
  EXPECT_NE(bad.find("bad.target:3"), std::string::npos) << bad;
  const std::string range = test_support::InputErrorOf([&] {
    BakeMakeHumanPerson(folder.path(), {"range", {{"range.target", 1.0}}}, 0);
  });
  EXPECT_NE(range.find("range.target:1"), std::string::npos) << range;
  const std::string absent = test_support::InputErrorOf([&] {
    BakeMakeHumanPerson(folder.path(), {"absent", {{"absent.target", 1.0}}}, 0);
  });
  EXPECT_NE(absent.find("absent.target"), std::string::npos) << absent;
}

}  // namespace
}  // namespace scanimate::sim
