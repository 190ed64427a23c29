#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/suggest_markers.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "scanimate/sim/shapes.h"
#include "testing/temp_folder.h"

namespace scanimate::retarget {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class CorrespondencesFileTest : public ::testing::Test {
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
  test_support::TempFolder folder_{"correspondences"};
};

TEST_F(CorrespondencesFileTest, ReadsTheDocumentedFormat) {
  const auto c = ReadCorrespondences(Write(
      R"({"version": 1, "pairs": [{"template": 3, "target": 17, "name": "left_knee"},
                                   {"template": 5, "target": 2}]})"));
  ASSERT_EQ(c.pairs.size(), 2u);
  EXPECT_EQ(c.pairs[0].template_triangle, 3);
  EXPECT_EQ(c.pairs[0].target_triangle, 17);
  EXPECT_EQ(c.pairs[0].name, "left_knee");
  EXPECT_EQ(c.pairs[1].name, "");
}

TEST_F(CorrespondencesFileTest, WriteThenReadIsIdentical) {
  Correspondences c;
  c.pairs = {{1, 2, "a"}, {7, 9, ""}};
  const auto path = folder_ / "out.json";
  WriteCorrespondences(path, c);
  const auto back = ReadCorrespondences(path);
  ASSERT_EQ(back.pairs.size(), 2u);
  EXPECT_EQ(back.pairs[1].template_triangle, 7);
  EXPECT_EQ(back.pairs[1].target_triangle, 9);
  EXPECT_EQ(back.pairs[0].name, "a");
}

TEST_F(CorrespondencesFileTest, MalformedFilesNameTheProblem) {
  EXPECT_THAT(ErrorOf("{\"version\": 1,\n \"pairs\": [\n {\"template\": 1,, }]}"),
              AllOf(HasSubstr("c.json"), HasSubstr("line 3"), HasSubstr("invalid JSON")));
  EXPECT_THAT(ErrorOf(R"({"pairs": []})"), HasSubstr("missing key \"version\""));
  EXPECT_THAT(ErrorOf(R"({"version": 3, "pairs": []})"), HasSubstr("unsupported \"version\" 3"));
  EXPECT_THAT(ErrorOf(R"({"version": 1})"), HasSubstr("missing array \"pairs\""));
  EXPECT_THAT(ErrorOf(R"({"version": 1, "pairs": [{"template": 1}]})"),
              AllOf(HasSubstr("pairs[0]"), HasSubstr("missing key \"target\"")));
  EXPECT_THAT(
      ErrorOf(
          R"({"version": 1, "pairs": [{"template": 1, "target": 2}, {"template": 1.5, "target": 2}]})"),
      AllOf(HasSubstr("pairs[1]"), HasSubstr("must be an integer")));
  EXPECT_THAT(ErrorOf(R"({"version": 1, "pairs": [{"template": -1, "target": 2}]})"),
              HasSubstr("not a valid triangle index"));
  EXPECT_THAT(ErrorOf(R"([1, 2])"), HasSubstr("top level must be a JSON object"));
}

TEST(ValidateCorrespondences, NamesEveryProblem) {
  const Mesh template_mesh = sim::MakeTube(0.1, 1.0, 4, 8);
  Mesh target = sim::MakeTube(0.1, 1.0, 4, 8);
  // A second component with no marker.
  const Mesh extra = sim::MakeTube(0.1, 1.0, 2, 6);
  const int offset = static_cast<int>(target.V.rows());
  Mesh both;
  both.V.resize(target.V.rows() + extra.V.rows(), 3);
  both.V << target.V, extra.V;
  both.F.resize(target.F.rows() + extra.F.rows(), 3);
  both.F << target.F, (extra.F.array() + offset).matrix();

  Correspondences c;
  c.pairs = {{0, 0, "a"}, {0, 1, "dup_template"}, {2, 0, "dup_target"}, {999, 1000, "far"}};
  try {
    ValidateCorrespondences(c, template_mesh, both, "markers.json");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_THAT(message, HasSubstr("markers.json"));
    EXPECT_THAT(message, HasSubstr("template triangle 0 already used by pair 0"));
    EXPECT_THAT(message, HasSubstr("target triangle 0 already used by pair 0"));
    EXPECT_THAT(message, HasSubstr("template triangle 999 out of range"));
    EXPECT_THAT(message, HasSubstr("target triangle 1000 out of range"));
    EXPECT_THAT(message, HasSubstr("has no marker"));
  }
  c.pairs = {{0, 0, ""}, {1, static_cast<int>(target.F.rows()), ""}};
  EXPECT_NO_THROW(ValidateCorrespondences(c, template_mesh, both, "markers.json"));
  c.pairs.clear();
  EXPECT_THROW(ValidateCorrespondences(c, template_mesh, both, "markers.json"), InputError);
}

TEST(ValidateCorrespondences, RejectsDegenerateMarkedTriangles) {
  Mesh template_mesh = sim::MakeTube(0.1, 1.0, 4, 8);
  Mesh target = template_mesh;
  // Collapse target triangle 5 and template triangle 7 to zero area.
  target.V.row(target.F(5, 1)) = target.V.row(target.F(5, 0));
  template_mesh.V.row(template_mesh.F(7, 2)) = template_mesh.V.row(template_mesh.F(7, 0));
  Correspondences c;
  c.pairs = {{7, 5, "knee"}};
  try {
    ValidateCorrespondences(c, template_mesh, target, "m.json");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("target triangle 5 is degenerate"));
    EXPECT_THAT(e.what(), HasSubstr("template triangle 7 is degenerate"));
    EXPECT_THAT(e.what(), HasSubstr("\"knee\""));
  }
}

TEST(NearestTriangleCorrespondences, PairsMatchingPlacesOfScaledShapes) {
  const Mesh template_mesh = sim::MakeTube(0.1, 1.0, 10, 12);
  const Mesh target = sim::MakeTube(0.2, 3.0, 30, 24);
  const auto c = NearestTriangleCorrespondences(template_mesh, target, {0, 50, 100});
  ASSERT_EQ(c.pairs.size(), 3u);
  for (const auto& pair : c.pairs) {
    auto centroid = [](const Mesh& m, int t) {
      return ((m.V.row(m.F(t, 0)) + m.V.row(m.F(t, 1)) + m.V.row(m.F(t, 2))) / 3.0).eval();
    };
    // Relative position along the tube agrees.
    EXPECT_NEAR(centroid(template_mesh, pair.template_triangle)[0] / 1.0,
                centroid(target, pair.target_triangle)[0] / 3.0, 0.06);
  }
}

TEST(NearestTriangleCorrespondences, LabelsKeepPairsOnTheirOwnPart) {
  const Mesh template_mesh = sim::MakeTube(0.1, 1.0, 10, 12);
  const Mesh target = sim::MakeTube(0.2, 3.0, 30, 24);
  // Label the target's triangles by their half along the tube, the
  // template's all as the far half: the pairs must land there although the
  // near half is closer for template triangle 0.
  auto centroid_x = [](const Mesh& m, int t) {
    return (m.V(m.F(t, 0), 0) + m.V(m.F(t, 1), 0) + m.V(m.F(t, 2), 0)) / 3.0;
  };
  const double target_middle = (target.V.col(0).minCoeff() + target.V.col(0).maxCoeff()) / 2;
  std::vector<int> target_labels(target.F.rows());
  for (int t = 0; t < target.F.rows(); ++t)
    target_labels[t] = centroid_x(target, t) > target_middle ? 1 : 0;
  const std::vector<int> template_labels(template_mesh.F.rows(), 1);
  const auto c = NearestTriangleCorrespondences(template_mesh, target, {0, 50, 100},
                                                template_labels, target_labels);
  ASSERT_EQ(c.pairs.size(), 3u);
  for (const auto& pair : c.pairs) EXPECT_EQ(target_labels[pair.target_triangle], 1);
  // No target triangle has label 2: no pair.
  const std::vector<int> absent(template_mesh.F.rows(), 2);
  EXPECT_TRUE(NearestTriangleCorrespondences(template_mesh, target, {0}, absent, target_labels)
                  .pairs.empty());
  EXPECT_THROW(NearestTriangleCorrespondences(template_mesh, target, {0}, {1, 2}, target_labels),
               std::invalid_argument);
}

}  // namespace
}  // namespace scanimate::retarget
