#include "scanimate/core/output_location.h"

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

using test_support::InputErrorOf;
using test_support::TempFolder;

TEST(OutputLocation, AcceptsANewFolderUnderAWritableOneAndCreatesNothing) {
  TempFolder temp("output_location");
  const auto out = temp / "a" / "b";
  CheckOutputLocation(out, "--out");
  EXPECT_FALSE(std::filesystem::exists(temp / "a"));
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(temp.path())) {
    ++entries;
  }
  EXPECT_EQ(entries, 0u);
}

TEST(OutputLocation, RefusesUnusableLocationsNamingTheOption) {
  TempFolder temp("output_location");
  std::ofstream(temp / "file") << "x";
  EXPECT_NE(InputErrorOf([] { CheckOutputLocation("", "--out"); }).find("--out"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([&] { CheckOutputLocation(temp / "file", "--out"); }).find("not a folder"),
            std::string::npos);
  EXPECT_NE(
      InputErrorOf([&] { CheckOutputLocation(temp / "file" / "x", "--out"); }).find("is a file"),
      std::string::npos);
  EXPECT_NE(InputErrorOf([&] {
              CheckOutputLocation(temp / std::string(300, 'n'), "--out");
            }).find("name part"),
            std::string::npos);
  std::string deep;
  for (int i = 0; i < 500; ++i) deep += "/abcdefghij";
  EXPECT_NE(InputErrorOf([&] { CheckOutputLocation(deep, "--out"); }).find("limit"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([] { CheckOutputLocation("/proc/x", "--out"); }).find("cannot create"),
            std::string::npos);
}

}  // namespace
}  // namespace scanimate
