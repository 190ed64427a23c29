// core/checked_file.h: what is written reads back in pieces, whole; a file
// cut short, changed, lengthened, missing or read too far or not far enough
// is refused with a reason, never read as data.
#include "scanimate/core/checked_file.h"

#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Three megabytes (more than the reader's buffer) of a pattern zstd cannot
// shrink to nothing, after a small header.
std::string Content() {
  std::string content = "header";
  std::vector<std::uint32_t> numbers(3 << 18);
  std::uint32_t x = 12345;
  for (auto& n : numbers) n = (x = x * 1664525u + 1013904223u);
  content.append(reinterpret_cast<const char*>(numbers.data()), numbers.size() * 4);
  return content;
}

// Reads `content`'s size back in two pieces and asks AtEnd; the reason
// when anything failed, empty when all held.
std::string ReadBack(const fs::path& file, std::size_t size) {
  CheckedFileReader in(file);
  std::string header(6, '\0');
  std::string rest(size - 6, '\0');
  if (in.Read(header.data(), header.size()) && in.Read(rest.data(), rest.size()) && in.AtEnd())
    return "";
  EXPECT_FALSE(in.ok());
  return in.why();
}

TEST(CheckedFile, WhatIsWrittenReadsBackInPieces) {
  test_support::TempFolder temp("checked_file");
  const fs::path file = temp.path() / "f.bin";
  const std::string content = Content();
  WriteCheckedFile(file, content);
  CheckedFileReader in(file);
  ASSERT_TRUE(in.ok()) << in.why();
  EXPECT_EQ(in.remaining(), content.size());
  std::string header(6, '\0'), rest(content.size() - 6, '\0');
  ASSERT_TRUE(in.Read(header.data(), header.size()));
  EXPECT_EQ(in.remaining(), content.size() - 6);
  ASSERT_TRUE(in.Read(rest.data(), rest.size()));
  EXPECT_TRUE(in.AtEnd()) << in.why();
  EXPECT_EQ(header + rest, content);
  // Overwriting leaves no temporary file beside it.
  WriteCheckedFile(file, "again");
  EXPECT_EQ(std::distance(fs::directory_iterator(temp.path()), fs::directory_iterator()), 1);
}

TEST(CheckedFile, DamageIsRefusedWithAReason) {
  test_support::TempFolder temp("checked_file");
  const fs::path file = temp.path() / "f.bin";
  const std::string content = Content();
  auto fresh = [&] {
    WriteCheckedFile(file, content);
    return fs::file_size(file);
  };
  EXPECT_THAT(CheckedFileReader(temp.path() / "none").why(), HasSubstr("missing"));

  fs::resize_file(file, fresh() - 10);  // the checksum's end cut off
  EXPECT_THAT(ReadBack(file, content.size()), HasSubstr("cut short"));
  fs::resize_file(file, fresh() / 2);
  EXPECT_THAT(ReadBack(file, content.size()), HasSubstr("cut short"));

  const auto size = fresh();
  {
    std::fstream bytes(file, std::ios::in | std::ios::out | std::ios::binary);
    bytes.seekg(static_cast<std::streamoff>(size / 2));
    char byte = 0;
    bytes.read(&byte, 1);
    byte = static_cast<char>(byte ^ 0x10);
    bytes.seekp(static_cast<std::streamoff>(size / 2));
    bytes.write(&byte, 1);
  }
  EXPECT_THAT(ReadBack(file, content.size()), HasSubstr("corrupt"));

  fresh();
  std::ofstream(file, std::ios::app | std::ios::binary) << "x";
  EXPECT_THAT(ReadBack(file, content.size()), HasSubstr("bytes after the frame"));

  std::ofstream(file, std::ios::trunc) << "not a checked file\n";
  EXPECT_THAT(CheckedFileReader(file).why(), HasSubstr("corrupt"));

  // Read too far, or stop short of the end: refused too.
  fresh();
  EXPECT_THAT(ReadBack(file, content.size() + 1), HasSubstr("ends before"));
  EXPECT_THAT(ReadBack(file, content.size() - 1), HasSubstr("bytes after the last field"));
  EXPECT_EQ(ReadBack(file, content.size()), "");
}

}  // namespace
}  // namespace scanimate
