#include "scanimate/sim/performer_spec.h"

#include <gtest/gtest.h>

#include "scanimate/core/error.h"
#include "testing/input_error.h"

namespace scanimate::sim {
namespace {

using test_support::InputErrorOf;

// Each refused before any body is built, naming what the user typed.
TEST(PerformerSpecTest, BadSpecsNameTheOptionAtFault) {
  PerformerSpec unknown;
  unknown.performer = "nobody";
  EXPECT_NE(InputErrorOf([&] { MakePerformer(unknown); }).find("nobody"), std::string::npos);

  PerformerSpec subdivisions;
  subdivisions.performer = "makehuman:heavy_male";
  subdivisions.makehuman_dir = "/nonexistent";
  subdivisions.makehuman_subdivisions = 5;
  EXPECT_NE(InputErrorOf([&] { MakePerformer(subdivisions); }).find("--makehuman-subdivisions"),
            std::string::npos);

  PerformerSpec triangles;
  triangles.triangles = 10;
  EXPECT_NE(InputErrorOf([&] { MakePerformer(triangles); }).find("--performer/--triangles"),
            std::string::npos);

  PerformerSpec missing_file;
  missing_file.performer = "/nonexistent/body.ply";
  EXPECT_NE(InputErrorOf([&] { MakePerformer(missing_file); }).find("/nonexistent/body.ply"),
            std::string::npos);
}

}  // namespace
}  // namespace scanimate::sim
