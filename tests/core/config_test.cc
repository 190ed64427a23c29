// The config reader: every class of YAML mistake is one line naming the
// file, the line of the value at fault and its key path.
#include "scanimate/core/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "testing/input_error.h"

namespace scanimate {
namespace {

using test_support::InputErrorOf;
using ::testing::HasSubstr;

TEST(ConfigTest, ReadsTypedValuesWithDefaults) {
  const ConfigNode root = ParseConfig(
      "name: cam0\nrate: 25.5\ncount: +3\non: yes\nlist:\n  - a\n  - b\nfolder: plates\n",
      "/etc/x/a.yaml");
  EXPECT_EQ(root.String("name", ""), "cam0");
  EXPECT_EQ(root.String("absent", "fallback"), "fallback");
  EXPECT_DOUBLE_EQ(root.Number("rate", 0, 0, 100), 25.5);
  EXPECT_EQ(root.Integer("count", 0, 0, 10), 3);
  EXPECT_TRUE(root.Bool("on", false));
  EXPECT_EQ(root["list"].AsStrings(), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(root.Path("folder"), std::filesystem::path("/etc/x/plates"));
  EXPECT_FALSE(root.OptionalNumber("absent", 0, 1).has_value());
  EXPECT_EQ(root["list"][1].path(), "list[1]");
  EXPECT_EQ(root["list"][1].line(), 7);
}

TEST(ConfigTest, AnUnterminatedQuoteIsNamedNotAMissingKey) {
  for (const char* text : {"a: 1\nb: \"abc\nc: 2\n", "a: 1\nb: 'abc\nc: 2\n"}) {
    EXPECT_EQ(InputErrorOf([&] { ParseConfig(text, "q.yaml"); }),
              std::string("q.yaml:2: b: unterminated quote (") + text[8] +
                  " never closes, so the rest of the file would be this value)");
  }
  // Quotes that close (also across lines, and with escapes) are fine.
  const ConfigNode root = ParseConfig("a: \"x \\\" y\"\nb: 'it''s'\nc: \"two\n  lines\"\n", "q");
  EXPECT_EQ(root.String("a", ""), "x \" y");
  EXPECT_EQ(root.String("b", ""), "it's");
}

TEST(ConfigTest, ARepeatedKeyIsRefusedWithBothLines) {
  EXPECT_EQ(InputErrorOf([] { ParseConfig("a: 1\nb: 2\na: 3\n", "d.yaml"); }),
            "d.yaml:3: a: appears twice in one map (first on line 1)");
  EXPECT_THAT(InputErrorOf([] { ParseConfig("cameras:\n  - name: x\n    name: y\n", "d.yaml"); }),
              HasSubstr("d.yaml:3: cameras[0].name: appears twice"));
}

TEST(ConfigTest, AValuesErrorNamesTheValuesOwnLine) {
  const ConfigNode root = ParseConfig("top:\n  a: 1\n\n\n  rate: fast\n", "l.yaml");
  EXPECT_EQ(InputErrorOf([&] { root["top"].Number("rate", 0, 0, 1); }),
            "l.yaml:5: top.rate: 'fast' is not a number");
  EXPECT_EQ(InputErrorOf([&] { root["top"].Required("name"); }), "l.yaml:2: top.name: missing");
  EXPECT_EQ(InputErrorOf([&] { root["top"].CheckKeys({"a"}); }),
            "l.yaml:5: top.rate: unknown key (expected one of: a)");
}

TEST(ConfigTest, NumbersMustBeFiniteAndInRange) {
  const ConfigNode root = ParseConfig(
      "big: 1e400\nnan: .nan\ninf: -.inf\nneg: -1\nword: 1x\ncount: 1.5\nhuge: "
      "99999999999999999999\n",
      "n.yaml");
  EXPECT_EQ(InputErrorOf([&] { root.Number("big", 0, 0, 1); }),
            "n.yaml:1: big: '1e400' is out of range (beyond what a double holds)");
  EXPECT_THAT(InputErrorOf([&] { root.Number("nan", 0, 0, 1); }),
              HasSubstr("n.yaml:2: nan: '.nan' is not a finite number"));
  EXPECT_THAT(InputErrorOf([&] { root.Number("inf", 0, -1e300, 1); }),
              HasSubstr("n.yaml:3: inf: '-.inf' is not a finite number"));
  EXPECT_THAT(InputErrorOf([&] { root.Number("neg", 0, 0, 1); }),
              HasSubstr("n.yaml:4: neg: must be in [0, 1], not -1"));
  EXPECT_THAT(InputErrorOf([&] { root.Number("word", 0, 0, 1); }),
              HasSubstr("'1x' is not a number"));
  EXPECT_THAT(InputErrorOf([&] { root.Integer("count", 0, 0, 9); }),
              HasSubstr("n.yaml:6: count: '1.5' is not an integer"));
  EXPECT_THAT(InputErrorOf([&] { root.Integer("huge", 0, 0, 9); }), HasSubstr("out of range"));
}

TEST(ConfigTest, TheParsersOwnErrorKeepsItsLine) {
  EXPECT_THAT(InputErrorOf([] { ParseConfig("a: 1\nb: [1,\n", "p.yaml"); }),
              HasSubstr("p.yaml:3: end of sequence flow not found"));
  EXPECT_EQ(InputErrorOf([] { LoadConfig("/nonexistent/absent.yaml"); }),
            "/nonexistent/absent.yaml: missing or unreadable");
}

}  // namespace
}  // namespace scanimate
