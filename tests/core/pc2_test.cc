#include "scanimate/core/pc2.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdint>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanimate/core/error.h"
#include "scanimate/core/progress.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class Pc2Test : public ::testing::Test {
 protected:
  std::vector<std::string> Entries() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) {
      names.push_back(entry.path().filename().string());
    }
    return names;
  }
  std::string ReadBytes(const fs::path& path) const {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  fs::path WriteBytes(const std::string& name, const std::string& bytes) const {
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
    return dir_ / name;
  }

  test_support::TempFolder folder_{"pc2"};
  const fs::path& dir_ = folder_.path();
};

using test_support::InputErrorOf;

Vertices Frame(int num_points, float offset) {
  Vertices V(num_points, 3);
  for (int p = 0; p < num_points; ++p) V.row(p) << p + offset, -0.25 * p, offset * 0.5;
  return V;
}

// A finished three-frame cache of four points.
fs::path WriteSample(const fs::path& dir) {
  const fs::path path = dir / "anim.pc2";
  Pc2Writer writer(path, 4, /*start_frame=*/10, /*sample_rate=*/0.5f);
  for (int s = 0; s < 3; ++s) writer.Append(Frame(4, s + 0.125f));
  writer.Finish();
  return path;
}

TEST_F(Pc2Test, RoundTrip) {
  const fs::path path = WriteSample(dir_);
  EXPECT_EQ(fs::file_size(path), 32u + 3 * 4 * 12);
  const PointCache cache = ReadPc2(path);
  EXPECT_EQ(cache.num_points, 4);
  EXPECT_EQ(cache.start_frame, 10);
  EXPECT_EQ(cache.sample_rate, 0.5f);
  ASSERT_EQ(cache.frames.size(), 3u);
  for (int s = 0; s < 3; ++s) {
    // Values chosen to be exact in float32.
    EXPECT_EQ(cache.frames[s], Frame(4, s + 0.125f)) << "sample " << s;
  }
  EXPECT_THAT(Entries(), ::testing::ElementsAre("anim.pc2"));
  const std::string bytes = ReadBytes(path);
  EXPECT_EQ(std::memcmp(bytes.data(), "POINTCACHE2\0", 12), 0);
}

TEST_F(Pc2Test, ZeroSamplesIsValid) {
  {
    Pc2Writer writer(dir_ / "empty.pc2", 2);
    writer.Finish();
  }
  const PointCache cache = ReadPc2(dir_ / "empty.pc2");
  EXPECT_EQ(cache.num_points, 2);
  EXPECT_TRUE(cache.frames.empty());
}

TEST_F(Pc2Test, WrongMagicRejected) {
  std::string bytes = ReadBytes(WriteSample(dir_));
  bytes[0] = 'X';
  const std::string message = InputErrorOf([&] { ReadPc2(WriteBytes("magic.pc2", bytes)); });
  EXPECT_THAT(message, HasSubstr("magic.pc2"));
  EXPECT_THAT(message, HasSubstr("POINTCACHE2"));
}

TEST_F(Pc2Test, WrongVersionAndCountsRejected) {
  const std::string good = ReadBytes(WriteSample(dir_));
  std::string bytes = good;
  bytes[12] = 2;
  EXPECT_THAT(InputErrorOf([&] { ReadPc2(WriteBytes("version.pc2", bytes)); }),
              HasSubstr("version.pc2: unsupported PC2 version 2"));
  bytes = good;
  std::memset(bytes.data() + 16, 0, 4);
  EXPECT_THAT(InputErrorOf([&] { ReadPc2(WriteBytes("points.pc2", bytes)); }),
              HasSubstr("points.pc2: bad point count 0"));
  bytes = good;
  std::memset(bytes.data() + 28, 0xff, 4);
  EXPECT_THAT(InputErrorOf([&] { ReadPc2(WriteBytes("samples.pc2", bytes)); }),
              HasSubstr("samples.pc2: bad sample count -1"));
}

TEST_F(Pc2Test, TruncatedAndOversizedRejected) {
  const std::string good = ReadBytes(WriteSample(dir_));
  std::string message =
      InputErrorOf([&] { ReadPc2(WriteBytes("cut.pc2", good.substr(0, good.size() - 5))); });
  EXPECT_THAT(message, HasSubstr("cut.pc2"));
  EXPECT_THAT(message, HasSubstr("truncated"));
  message = InputErrorOf([&] { ReadPc2(WriteBytes("long.pc2", good + "x")); });
  EXPECT_THAT(message, HasSubstr("long.pc2"));
  EXPECT_THAT(message, HasSubstr("does not match"));
  message = InputErrorOf([&] { ReadPc2(WriteBytes("header.pc2", good.substr(0, 20))); });
  EXPECT_THAT(message, HasSubstr("header.pc2"));
  EXPECT_THAT(InputErrorOf([&] { ReadPc2(dir_ / "absent.pc2"); }), HasSubstr("absent.pc2"));
}

// A header whose points x samples x 12 wraps past 2^64 to exactly the file's
// size must not pass the size check (it used to, and ended in bad_alloc).
TEST_F(Pc2Test, HeaderSizeThatWrapsPast64BitsRejected) {
  std::string bytes = ReadBytes(WriteSample(dir_)).substr(0, 32) + std::string(32, '\0');
  const std::int32_t points = 842443544, samples = 1824726041;  // 12 p s = 2^64 + 32
  std::memcpy(bytes.data() + 16, &points, 4);
  std::memcpy(bytes.data() + 28, &samples, 4);
  const std::string message = InputErrorOf([&] { ReadPc2(WriteBytes("wrap.pc2", bytes)); });
  EXPECT_THAT(message, HasSubstr("wrap.pc2"));
  EXPECT_THAT(message,
              HasSubstr("842443544 points x 1824726041 samples need more than 2^64 bytes"));
}

// The plain huge header names the size it needs, unwrapped.
TEST_F(Pc2Test, HugeHeaderNamesTheSizeItNeeds) {
  std::string bytes = ReadBytes(WriteSample(dir_)).substr(0, 32);
  const std::int32_t points = 2000000000, samples = 700000000;  // 1.68e19 bytes: fits
  std::memcpy(bytes.data() + 16, &points, 4);
  std::memcpy(bytes.data() + 28, &samples, 4);
  const std::string message = InputErrorOf([&] { ReadPc2(WriteBytes("huge.pc2", bytes)); });
  EXPECT_THAT(message, HasSubstr("need 16800000000000000032 bytes): truncated"));
}

// A failing write says why (here the file-size limit: EFBIG).
TEST_F(Pc2Test, WriteErrorNamesTheSystemsReason) {
  struct rlimit old_limit;
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  std::string message;
  {
    Pc2Writer writer(dir_ / "limited.pc2", 10000);
    struct rlimit limit = old_limit;
    limit.rlim_cur = 4096;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
    message = InputErrorOf([&] { writer.Append(Frame(10000, 0)); });
    setrlimit(RLIMIT_FSIZE, &old_limit);
  }
  std::signal(SIGXFSZ, old_handler);
  EXPECT_THAT(message, HasSubstr("limited.pc2: write error in sample 0: "));
  EXPECT_THAT(message, HasSubstr(std::strerror(EFBIG)));
}

TEST_F(Pc2Test, UnfinishedWriterLeavesNoFile) {
  {
    Pc2Writer writer(dir_ / "partial.pc2", 3);
    writer.Append(Frame(3, 0));
    EXPECT_EQ(Entries().size(), 1u);  // the temporary file
  }
  EXPECT_TRUE(Entries().empty());
}

TEST_F(Pc2Test, WrongFrameSizeIsABug) {
  Pc2Writer writer(dir_ / "bad.pc2", 3);
  EXPECT_THROW(writer.Append(Frame(2, 0)), std::invalid_argument);
  EXPECT_THROW(Pc2Writer(dir_ / "none.pc2", 0), std::invalid_argument);
}

TEST_F(Pc2Test, UnwritableFolderIsAnInputError) {
  EXPECT_THAT(InputErrorOf([&] { Pc2Writer(dir_ / "no" / "such.pc2", 3); }), HasSubstr("such.pc2"));
}

// Progress writes plain lines when standard error is not a terminal (as
// under ctest).
TEST(ProgressTest, PlainLinesEveryTenPercent) {
  if (isatty(STDERR_FILENO)) GTEST_SKIP() << "standard error is a terminal";
  ::testing::internal::CaptureStderr();
  {
    Progress progress("frames", 50);
    for (int i = 0; i < 50; ++i) progress.Advance();
    progress.Done();
    progress.Done();  // once only
  }
  const std::string output = ::testing::internal::GetCapturedStderr();
  EXPECT_THAT(output, HasSubstr("frames: 0% (0/50)\n"));
  EXPECT_THAT(output, HasSubstr("frames: 40% (20/50)\n"));
  EXPECT_THAT(output, HasSubstr("frames: 100% (50/50)"));
  EXPECT_EQ(output.find("frames: 40%"), output.rfind("frames: 40%"));
  EXPECT_EQ(output.find("frames: 100%"), output.rfind("frames: 100%"));
}

TEST(ProgressTest, DestructorFinishes) {
  if (isatty(STDERR_FILENO)) GTEST_SKIP() << "standard error is a terminal";
  ::testing::internal::CaptureStderr();
  {
    Progress progress("solve", 4);
    progress.Advance(3);
  }
  EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("solve: 75% (3/4)"));
}

}  // namespace
}  // namespace scanimate
