// The correspondence tools' library (correspond/): the articulated template
// rebuilt from a labelled mesh, the suggestion for scans in the rest pose and
// in other poses, the review's warnings and the test-pose preview.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/correspond/preview.h"
#include "scanimate/correspond/review.h"
#include "scanimate/correspond/suggest.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/people.h"
#include "scanimate/tracking/template_body.h"
#include "testing/input_error.h"

namespace scanimate::correspond {
namespace {

#define EXPECT_INPUT_ERROR(statement, text) \
  EXPECT_THAT(test_support::InputErrorOf([&] { (void)statement; }), ::testing::HasSubstr(text))

using retarget::Correspondences;
using tracking::Bone;

// The template as `scanimate track` writes it (A-pose), and a generated
// person of other proportions as the scan.
struct Fixture {
  tracking::TemplateBody body;
  Mesh reference;
  ArticulatedTemplate articulated;
  sim::Person person;
  std::vector<int> person_bones;

  Fixture()
      : reference(body.ReferenceMesh(tracking::APose(45))),
        articulated(reference, body.triangle_bone(), "template_labels.json"),
        person(sim::GeneratePerson({sim::PersonPreset::kTallSlim, 0, 20000})),
        person_bones(sim::TriangleBones(person)) {}
};

const Fixture& Shared() {
  static const Fixture fixture;
  return fixture;
}

// The share of pairs whose scan triangle follows the template triangle's bone
// on the generated person (its true labels) or, with `or_neighbour`, the
// bone's parent or child: the person's skin weights split a joint's surface
// elsewhere than the template's segments end, so a marker at a segment's end
// may fall on its neighbour's label though it sits in the right place.
double SameBoneShare(const Fixture& f, const Correspondences& c, bool or_neighbour = false) {
  int same = 0;
  for (const auto& pair : c.pairs) {
    const int bone = f.body.triangle_bone()[pair.template_triangle];
    const int truth = f.person_bones[pair.target_triangle];
    same += bone == truth || (or_neighbour && (tracking::kBoneParent[bone] == truth ||
                                               tracking::kBoneParent[truth] == bone));
  }
  return c.pairs.empty() ? 0 : static_cast<double>(same) / c.pairs.size();
}

// Anchors as a studio would click them: one true pair on the head, the
// hands, the feet and the pelvis.
Correspondences TrueAnchors(const Fixture& f) {
  const std::vector<int> markers = tracking::TemplateMarkerTriangles(f.body.triangle_bone(), 2);
  const Correspondences truth = retarget::NearestTriangleCorrespondences(
      f.reference, f.person.rest_mesh, markers, f.body.triangle_bone(), f.person_bones);
  Correspondences anchors;
  for (Bone bone : {Bone::kHead, Bone::kLeftHand, Bone::kRightHand, Bone::kLeftFoot,
                    Bone::kRightFoot, Bone::kPelvis}) {
    for (const auto& pair : truth.pairs) {
      if (f.body.triangle_bone()[pair.template_triangle] == static_cast<int>(bone)) {
        anchors.pairs.push_back({pair.template_triangle, pair.target_triangle,
                                 std::string(tracking::BoneName(static_cast<int>(bone)))});
        break;
      }
    }
  }
  return anchors;
}

TEST(ArticulatedTemplateTest, ItsReferencePoseGivesTheReferenceMeshAndJointsSitAtTheSkeletons) {
  const Fixture& f = Shared();
  const Vertices posed = f.articulated.Pose(f.articulated.ReferencePose());
  EXPECT_LT((posed - f.reference.V).cwiseAbs().maxCoeff(), 1e-9);
  // The true joints: the skeleton's bone origins in the A-pose.
  std::array<tracking::RigidTransform<double>, tracking::kNumBones> world_from_bone;
  tracking::ComputeWorldFromBone<double>(f.body.skeleton().offsets(), tracking::APose(45).data(),
                                         &world_from_bone);
  for (int b = 1; b < tracking::kNumBones; ++b) {
    EXPECT_LT((f.articulated.joints()[b] - world_from_bone[b].translation).norm(), 0.06)
        << tracking::BoneName(b);
  }
}

TEST(ArticulatedTemplateTest, ALabelFileThatDoesNotFitIsRefusedNamingIt) {
  const Fixture& f = Shared();
  std::vector<int> short_labels(f.body.triangle_bone().begin(), f.body.triangle_bone().end() - 1);
  EXPECT_INPUT_ERROR(ArticulatedTemplate(f.reference, short_labels, "labels.json"),
                     "labels.json: 7679 labels for the 7680 triangles");
  std::vector<int> no_head = f.body.triangle_bone();
  for (int& label : no_head)
    if (label == static_cast<int>(Bone::kHead)) label = 0;
  EXPECT_INPUT_ERROR(ArticulatedTemplate(f.reference, no_head, "labels.json"),
                     "no triangle is labelled head");
}

TEST(SuggestTest, AScanInTheRestPoseGetsMarkersOnTheRightBodyParts) {
  const Fixture& f = Shared();
  const Suggestion s =
      SuggestCorrespondences(f.articulated, f.person.rest_mesh, {}, {}, "suggested.json");
  EXPECT_EQ(s.correspondences.pairs.size(), 96u);
  EXPECT_GT(SameBoneShare(f, s.correspondences), 0.75);
  EXPECT_GT(SameBoneShare(f, s.correspondences, true), 0.97);
  EXPECT_LT(s.fit_rms, 0.015 * s.body_height);
  EXPECT_TRUE(s.correspondences.fixed_components.empty());
  // The retarget core takes it.
  retarget::RetargetOptions direct;
  direct.method = retarget::RetargetMethod::kDirect;
  EXPECT_NO_THROW(retarget::Retargeter(f.person.rest_mesh, f.reference, s.correspondences, direct));
}

TEST(SuggestTest, AScanInAnotherPoseAndFrameIsPlacedByAFewAnchors) {
  const Fixture& f = Shared();
  // The person in another pose, turned, moved and in millimetres.
  tracking::PoseVector pose = f.person.rest_pose;
  pose[tracking::FirstDof(static_cast<int>(Bone::kLeftUpperArm))] += 0.6;
  pose[tracking::FirstDof(static_cast<int>(Bone::kRightThigh))] -= 0.5;
  Mesh scan{sim::PosePerson(f.person, pose), f.person.rest_mesh.F};
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int v = 0; v < scan.V.rows(); ++v)
    scan.V.row(v) =
        1000 * (turn * scan.V.row(v).transpose() + Eigen::Vector3d(2, 0, -1)).transpose();
  Correspondences anchors = TrueAnchors(f);
  ASSERT_EQ(anchors.pairs.size(), 6u);
  const Suggestion s = SuggestCorrespondences(f.articulated, scan, anchors, {}, "suggested.json");
  EXPECT_GT(SameBoneShare(f, s.correspondences), 0.75);
  EXPECT_GT(SameBoneShare(f, s.correspondences, true), 0.97);
  // The scale found: millimetres, and the person's height over the template's.
  EXPECT_NEAR(std::exp(s.pose[3]),
              1000 * f.person.shape.Height() / f.body.skeleton().shape().Height(), 150);
  EXPECT_LT(s.fit_rms, 0.015 * s.body_height);
  EXPECT_LT(s.anchor_rms, 0.05 * s.body_height);
}

TEST(SuggestTest, TooFewOrOutOfRangeAnchorsAreRefusedNamingThem) {
  const Fixture& f = Shared();
  Correspondences two;
  two.source = "anchors.json";
  two.pairs = {{0, 0, "head"}, {100, 100, "hand"}};
  EXPECT_INPUT_ERROR(SuggestCorrespondences(f.articulated, f.person.rest_mesh, two, {}, "out.json"),
                     "anchors.json: 2 anchor pair(s): at least 3");
  Correspondences far = two;
  far.pairs.push_back({1, 99999999, "left_foot"});
  EXPECT_INPUT_ERROR(SuggestCorrespondences(f.articulated, f.person.rest_mesh, far, {}, "out.json"),
                     "anchors.json: pairs[2] (left_foot): a triangle index out of range");
}

TEST(SuggestTest, APedestalIsKeptAtRestAndSaidSo) {
  const Fixture& f = Shared();
  // A flat box under the feet, apart from the body.
  Mesh scan = f.person.rest_mesh;
  const int base = static_cast<int>(scan.V.rows());
  scan.V.conservativeResize(base + 8, 3);
  for (int k = 0; k < 8; ++k)
    scan.V.row(base + k) << (k & 1 ? 0.4 : -0.4), (k & 2 ? -0.05 : -0.15), (k & 4 ? 0.4 : -0.4);
  const int faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                            {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  const int first = static_cast<int>(scan.F.rows());
  scan.F.conservativeResize(first + 12, 3);
  for (int k = 0; k < 12; ++k)
    scan.F.row(first + k) << base + faces[k][0], base + faces[k][1], base + faces[k][2];
  const Suggestion s = SuggestCorrespondences(f.articulated, scan, {}, {}, "suggested.json");
  ASSERT_EQ(s.correspondences.fixed_components.size(), 1u);
  EXPECT_EQ(s.correspondences.fixed_components[0].name, "below the feet");
  for (const auto& pair : s.correspondences.pairs) EXPECT_LT(pair.target_triangle, first);
  bool said = false;
  for (const auto& note : s.notes) said |= note.find("below the feet: fixed") != std::string::npos;
  EXPECT_TRUE(said);
}

// The real statue in ../shared/data (a dress, hands on the hip and at the
// side, a pedestal welded to the feet): six anchors clicked once
// (tests/correspond/data/dancing_girl_anchors.json, template triangles of
// any TemplateBody), then the suggestion and a retarget with it.
TEST(SuggestTest, TheDancingGirlStatueIsMarkedFromSixAnchorsAndRetargets) {
  const std::filesystem::path statue =
      std::filesystem::path(SCANIMATE_SHARED_DATA) / "scans" / "DancingGirl.obj";
  if (!std::filesystem::exists(statue))
    GTEST_SKIP() << statue << " absent: ../shared/data is needed";
  const Fixture& f = Shared();
  const Mesh scan = ReadMesh(statue);
  const Correspondences anchors =
      retarget::ReadCorrespondences(std::filesystem::path(SCANIMATE_SOURCE_DIR) /
                                    "tests/correspond/data/dancing_girl_anchors.json");
  ASSERT_EQ(anchors.pairs.size(), 6u);
  const Suggestion s = SuggestCorrespondences(f.articulated, scan, anchors, {}, "suggested.json");
  EXPECT_GE(s.correspondences.pairs.size(), 90u);
  // The anchors hold: each lands within 6 % of the statue's height.
  EXPECT_LT(s.anchor_rms, 0.06 * s.body_height);
  // The 12-triangle fragment beside the arm is kept at rest.
  ASSERT_EQ(s.correspondences.fixed_components.size(), 1u);
  EXPECT_EQ(s.correspondences.fixed_components[0].name, "a loose fragment");
  // Each hand's markers lie near its anchor, on the scan.
  const Eigen::MatrixX3d centroids = [&] {
    Eigen::MatrixX3d c(scan.F.rows(), 3);
    for (int t = 0; t < scan.F.rows(); ++t)
      c.row(t) =
          (scan.V.row(scan.F(t, 0)) + scan.V.row(scan.F(t, 1)) + scan.V.row(scan.F(t, 2))) / 3;
    return c;
  }();
  for (const auto& anchor : anchors.pairs) {
    if (anchor.name.find("hand") == std::string::npos) continue;
    const int bone = f.body.triangle_bone()[anchor.template_triangle];
    for (const auto& pair : s.correspondences.pairs) {
      if (f.body.triangle_bone()[pair.template_triangle] != bone) continue;
      EXPECT_LT(
          (centroids.row(pair.target_triangle) - centroids.row(anchor.target_triangle)).norm(), 0.2)
          << anchor.name << " marker " << pair.name;
    }
  }
  const std::vector<PreviewFrame> frames =
      RetargetToTestPoses(f.articulated, scan, s.correspondences);
  ASSERT_EQ(frames.size(), 3u);
  for (const auto& frame : frames) EXPECT_TRUE(frame.scan.allFinite()) << frame.name;
}

std::vector<WarningKind> Kinds(const Review& review) {
  std::vector<WarningKind> kinds;
  for (const auto& w : review.warnings) kinds.push_back(w.kind);
  return kinds;
}

bool Has(const Review& review, WarningKind kind, std::optional<int> pair = std::nullopt) {
  for (const auto& w : review.warnings)
    if (w.kind == kind && (!pair || w.pair == pair)) return true;
  return false;
}

TEST(ReviewTest, AGoodSuggestionHasNoErrorsAndNoSideOrFewMarkerWarnings) {
  const Fixture& f = Shared();
  const Suggestion s =
      SuggestCorrespondences(f.articulated, f.person.rest_mesh, {}, {}, "suggested.json");
  const Review review =
      ReviewCorrespondences(s.correspondences, f.articulated, f.person.rest_mesh, "c.json");
  EXPECT_TRUE(review.ok());
  EXPECT_TRUE(review.warnings.empty()) << review.warnings.front().message;
}

TEST(ReviewTest, SwappedSidesFewMarkersAndAnUnmarkedScanAreWarnedAbout) {
  const Fixture& f = Shared();
  Correspondences c =
      SuggestCorrespondences(f.articulated, f.person.rest_mesh, {}, {}, "suggested.json")
          .correspondences;
  // The first left-hand marker moved onto a right-hand triangle of the scan.
  int swapped = -1;
  for (int k = 0; k < static_cast<int>(c.pairs.size()) && swapped < 0; ++k) {
    if (f.body.triangle_bone()[c.pairs[k].template_triangle] != static_cast<int>(Bone::kLeftHand))
      continue;
    for (int t = 0; t < static_cast<int>(f.person_bones.size()); ++t) {
      if (f.person_bones[t] == static_cast<int>(Bone::kRightHand)) {
        c.pairs[k].target_triangle = t;
        swapped = k;
        break;
      }
    }
  }
  ASSERT_GE(swapped, 0);
  const Review review = ReviewCorrespondences(c, f.articulated, f.person.rest_mesh, "c.json");
  EXPECT_TRUE(Has(review, WarningKind::kSideMismatch, swapped));
  // Only that one: the rest are on their side.
  int sides = 0;
  for (auto kind : Kinds(review)) sides += kind == WarningKind::kSideMismatch;
  EXPECT_EQ(sides, 1);

  // Three markers: every segment but at most one has too few, and none of
  // the scan is unmarked (one component).
  Correspondences three;
  three.pairs.assign(c.pairs.begin(), c.pairs.begin() + 3);
  const Review few = ReviewCorrespondences(three, f.articulated, f.person.rest_mesh, "c.json");
  int segments = 0;
  for (auto kind : Kinds(few)) segments += kind == WarningKind::kFewMarkers;
  EXPECT_GE(segments, 15);
  EXPECT_FALSE(Has(few, WarningKind::kComponentWithoutMarker));

  // No markers at all: the scan's one component is unmarked, and the
  // validation's error says so.
  const Review none = ReviewCorrespondences({}, f.articulated, f.person.rest_mesh, "c.json");
  EXPECT_TRUE(Has(none, WarningKind::kComponentWithoutMarker));
  EXPECT_FALSE(none.ok());

  // An index out of range is an invalid pair, not a crash.
  Correspondences bad = three;
  bad.pairs[1].target_triangle = 1 << 30;
  const Review invalid = ReviewCorrespondences(bad, f.articulated, f.person.rest_mesh, "c.json");
  EXPECT_TRUE(Has(invalid, WarningKind::kInvalid, 1));
  EXPECT_FALSE(invalid.ok());
}

TEST(ReviewTest, ADegenerateMarkerTriangleIsWarnedAbout) {
  const Fixture& f = Shared();
  Correspondences c =
      SuggestCorrespondences(f.articulated, f.person.rest_mesh, {}, {}, "suggested.json")
          .correspondences;
  Mesh scan = f.person.rest_mesh;
  const int t = c.pairs[5].target_triangle;
  scan.V.row(scan.F(t, 1)) = scan.V.row(scan.F(t, 0));  // two corners in one place
  scan.V.row(scan.F(t, 2)) = scan.V.row(scan.F(t, 0));
  const Review review = ReviewCorrespondences(c, f.articulated, scan, "c.json");
  EXPECT_TRUE(Has(review, WarningKind::kDegenerateTriangle, 5));
}

TEST(PreviewTest, TheArmsRaisedPoseLiftsTheScansHands) {
  const Fixture& f = Shared();
  const Suggestion s =
      SuggestCorrespondences(f.articulated, f.person.rest_mesh, {}, {}, "suggested.json");
  const std::vector<PreviewFrame> frames =
      RetargetToTestPoses(f.articulated, f.person.rest_mesh, s.correspondences);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].name, "arms raised");
  double rest_hand = 0, raised_hand = 0;
  int count = 0;
  for (int v = 0; v < f.person.rest_mesh.V.rows(); ++v) {
    if (f.person.weights.bones(v, 0) != static_cast<int>(Bone::kLeftHand)) continue;
    rest_hand += f.person.rest_mesh.V(v, 1);
    raised_hand += frames[0].scan(v, 1);
    ++count;
  }
  ASSERT_GT(count, 0);
  // A 1.9 m person's hand goes from below the shoulder to above it.
  EXPECT_GT((raised_hand - rest_hand) / count, 0.4);
  for (const auto& frame : frames) {
    EXPECT_EQ(frame.scan.rows(), f.person.rest_mesh.V.rows());
    EXPECT_TRUE(frame.scan.allFinite()) << frame.name;
  }
  // Without markers the preview says why.
  EXPECT_THROW(RetargetToTestPoses(f.articulated, f.person.rest_mesh, {}), InputError);
}

}  // namespace
}  // namespace scanimate::correspond
