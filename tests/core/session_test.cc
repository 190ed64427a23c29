#include "scanimate/core/session.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session_inspect.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::TempFolder;
using ::testing::HasSubstr;

SessionInfo SmallInfo(bool has_masks) {
  SessionInfo info;
  info.rig = "test-rig";
  info.fps = 30;
  info.width = 32;
  info.height = 24;
  info.cameras = {"cam0", "cam1", "cam2"};
  info.start_time_utc = "2026-12-12T10:00:00Z";
  info.synthetic = true;
  info.has_masks = has_masks;
  info.notes = {{"performer", "average"}, {"faults", "none"}};
  return info;
}

cv::Mat RandomImage(int type, int seed, cv::Size size = cv::Size(32, 24)) {
  cv::Mat image(size, type);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// Writes 5 frames per camera; camera 1 drops frame 2.
void WriteSmallSession(const fs::path& folder, bool finish, int format_version = 2) {
  SessionInfo info = SmallInfo(/*has_masks=*/true);
  info.format_version = format_version;
  SessionWriter writer(folder, info);
  for (int c = 0; c < 3; ++c) writer.WriteBackground(c, RandomImage(CV_8UC3, 100 + c));
  writer.StartGroundTruthTable("joints", {"frame_index", "x", "y"});
  for (int k = 0; k < 5; ++k) {
    for (int c = 0; c < 3; ++c) {
      if (c == 1 && k == 2) continue;
      const FrameStamp stamp{k, 1'000'000'000LL * k + 17 * c,
                             2'000'000'000LL + 33'333'333LL * k + c};
      writer.WriteFrame(c, stamp, RandomImage(CV_8UC3, 10 * k + c),
                        RandomImage(CV_8UC1, 1000 + 10 * k + c) > 128);
      writer.WriteGroundTruthMask(c, k, RandomImage(CV_8UC1, 2000 + 10 * k + c) > 100);
    }
    writer.AppendGroundTruthRow("joints", {double(k), 0.1 * k, -1.0 / 3.0 + k});
  }
  if (finish) writer.Finish();
}

// Both formats: 2 is what is written now, 1 (PNG per frame) still reads.
class SessionFormatTest : public ::testing::TestWithParam<int> {};
INSTANTIATE_TEST_SUITE_P(Versions, SessionFormatTest, ::testing::Values(1, 2));

TEST_P(SessionFormatTest, WrittenAndReadBackIsIdentical) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/true, GetParam());
  EXPECT_EQ(fs::exists(folder / "cam0" / "frames-000000.zst"), GetParam() == 2);
  EXPECT_EQ(fs::exists(folder / "cam0" / "frames" / "000000.png"), GetParam() == 1);

  const SessionReader reader(folder);
  EXPECT_TRUE(reader.warnings().empty()) << reader.warnings().front();
  const SessionInfo& info = reader.info();
  EXPECT_EQ(info.format_version, GetParam());
  const SessionInfo expected = SmallInfo(true);
  EXPECT_EQ(info.rig, expected.rig);
  EXPECT_EQ(info.fps, expected.fps);
  EXPECT_EQ(info.width, expected.width);
  EXPECT_EQ(info.height, expected.height);
  EXPECT_EQ(info.cameras, expected.cameras);
  EXPECT_EQ(info.start_time_utc, expected.start_time_utc);
  EXPECT_EQ(info.notes, expected.notes);
  EXPECT_TRUE(info.synthetic);
  EXPECT_TRUE(reader.has_ground_truth());
  ASSERT_EQ(reader.num_cameras(), 3);
  EXPECT_EQ(reader.CameraIndex("cam2"), 2);
  EXPECT_EQ(reader.CameraIndex("cam9"), -1);

  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(Identical(reader.ReadBackground(c), RandomImage(CV_8UC3, 100 + c)));
    const auto& frames = reader.frames(c);
    ASSERT_EQ(frames.size(), c == 1 ? 4u : 5u);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const int k = static_cast<int>(frames[i].frame_index);
      EXPECT_EQ(frames[i], (FrameStamp{k, 1'000'000'000LL * k + 17 * c,
                                       2'000'000'000LL + 33'333'333LL * k + c}));
      EXPECT_TRUE(Identical(reader.ReadFrame(c, i), RandomImage(CV_8UC3, 10 * k + c)));
      EXPECT_TRUE(Identical(reader.ReadMask(c, i), RandomImage(CV_8UC1, 1000 + 10 * k + c) > 128));
      EXPECT_TRUE(Identical(reader.ReadGroundTruthMask(c, k),
                            RandomImage(CV_8UC1, 2000 + 10 * k + c) > 100));
    }
  }
  EXPECT_EQ(reader.FindFrame(1, 2), -1);
  EXPECT_EQ(reader.FindFrame(1, 3), 2);

  const GroundTruthTable table = reader.ReadGroundTruthTable("joints");
  EXPECT_EQ(table.columns, (std::vector<std::string>{"frame_index", "x", "y"}));
  ASSERT_EQ(table.rows.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(table.rows[k], (std::vector<double>{double(k), 0.1 * k, -1.0 / 3.0 + k}));
  }
}

TEST(SessionTest, UnfinishedSessionAndPartialLastLineAreReadWithWarnings) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/false);
  std::ofstream(folder / "cam0" / "timestamps.csv", std::ios::app) << "5,123";  // a crash mid-line
  const SessionReader reader(folder);
  ASSERT_EQ(reader.warnings().size(), 2u);
  EXPECT_THAT(reader.warnings()[0], HasSubstr("not finished"));
  EXPECT_THAT(reader.warnings()[1], HasSubstr("cam0/timestamps.csv:7: partial last line"));
  EXPECT_EQ(reader.frames(0).size(), 5u);
}

// The warnings reach the user: whoever opens the session (replay://, scan,
// the offline tools) logs them, once per process.
TEST(SessionTest, WarningsAreLoggedWhenASessionIsOpened) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/false);
  std::ofstream(folder / "cam1" / "timestamps.csv", std::ios::app) << "5,1";
  std::ostringstream log;
  const auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>(
      "test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log)));
  { const SessionReader reader(folder); }
  { const SessionReader again(folder); }
  spdlog::set_default_logger(previous);
  const std::string text = log.str();
  EXPECT_THAT(text, HasSubstr("session.yaml: the session was not finished"));
  EXPECT_THAT(text, HasSubstr("cam1/timestamps.csv:6: partial last line ignored"));
  EXPECT_EQ(text.find("not finished"), text.rfind("not finished")) << "logged once: " << text;
}

// The integers of the index line of the k-th listed frame.
std::vector<std::int64_t> IndexFields(const fs::path& index, int k) {
  std::ifstream in(index);
  std::string line;
  for (int n = 0; n <= k + 1; ++n) std::getline(in, line);
  std::vector<std::int64_t> fields;
  std::stringstream parts(line);
  for (std::string field; std::getline(parts, field, ',');) fields.push_back(std::stoll(field));
  return fields;
}

// Every pixel format round-trips bit for bit through the chunk store, with
// the worst case for its prediction (noise) and a frame that is a view into
// a larger image (not continuous). 37 x 23: the inverse prediction's 16-byte
// vectors leave a tail in every format, and its groups of 4 rows a row.
TEST(SessionTest, ChunkStoreIsBitExactInEveryPixelFormat) {
  TempFolder temp("session");
  for (PixelFormat format : {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerBggr8}) {
    const fs::path folder = temp.path() / std::string(PixelFormatName(format));
    SessionInfo info = SmallInfo(/*has_masks=*/true);
    info.pixel_format = format;
    info.width = 37;
    info.height = 23;
    const int type = format == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1;
    std::vector<cv::Mat> frames;
    {
      SessionWriter writer(folder, info);
      for (int k = 0; k < 4; ++k) {
        cv::Mat larger(40, 50, type);
        cv::RNG(k).fill(larger, cv::RNG::UNIFORM, 0, 256);
        if (k == 1) larger.setTo(cv::Scalar::all(255));  // flat: wraps every residual to 0
        if (k == 2) larger(cv::Rect(0, 0, 50, 20)).setTo(cv::Scalar::all(0));
        frames.push_back(larger(cv::Rect(7, 5, 37, 23)));
        for (int c = 0; c < 3; ++c) {
          writer.WriteFrame(c, FrameStamp{k, k, k}, frames.back(),
                            RandomImage(CV_8UC1, 50 * k + c, cv::Size(37, 23)) > 99);
        }
      }
      writer.Finish();
    }
    const SessionReader reader(folder);
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 4; ++k) {
        EXPECT_TRUE(Identical(reader.ReadFrame(c, k), frames[k]))
            << PixelFormatName(format) << " camera " << c << " frame " << k;
        EXPECT_TRUE(Identical(reader.ReadMask(c, k),
                              RandomImage(CV_8UC1, 50 * k + c, cv::Size(37, 23)) > 99));
      }
    }
  }
}

// A damaged chunk: the frame at fault is an error naming the camera and the
// frame; the frames before it (and, for a flipped byte, after it) still read.
TEST(SessionTest, DamagedChunkNamesCameraAndFrame) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/true);
  const fs::path cam2 = folder / "cam2" / "frames-000000.zst";
  const fs::path cam0 = folder / "cam0" / "frames-000000.zst";
  // Truncate cam2 in the middle of frame 3's image; flip a byte in cam0's chunk.
  const std::int64_t frame3 = IndexFields(folder / "cam2" / "timestamps.csv", 3)[4];
  ASSERT_GT(frame3, 0);
  fs::resize_file(cam2, static_cast<std::uintmax_t>(frame3) + 20);
  {
    std::fstream file(cam0, std::ios::in | std::ios::out | std::ios::binary);
    file.seekg(static_cast<std::streamoff>(fs::file_size(cam0) / 5 + 200));
    const char byte = static_cast<char>(file.peek());
    file.seekp(static_cast<std::streamoff>(fs::file_size(cam0) / 5 + 200));
    file.put(static_cast<char>(byte ^ 0x5a));
  }
  const SessionReader reader(folder);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NO_THROW(reader.ReadFrame(2, k));
  const std::string truncated = InputErrorOf([&] { reader.ReadFrame(2, 3); });
  EXPECT_THAT(truncated, AllOf(HasSubstr("cam2/frames-000000.zst"),
                               HasSubstr("camera cam2, frame 3"), HasSubstr("truncated")));
  EXPECT_THAT(InputErrorOf([&] { reader.ReadMask(2, 4); }),
              AllOf(HasSubstr("camera cam2, frame 4: mask"), HasSubstr("truncated")));
  // cam0: one frame (of 5, ~a fifth of the chunk each) is corrupt, the others read.
  int corrupt = 0;
  for (std::size_t k = 0; k < 5; ++k) {
    try {
      reader.ReadFrame(0, k);
      reader.ReadMask(0, k);
    } catch (const InputError& e) {
      ++corrupt;
      EXPECT_THAT(e.what(), AllOf(HasSubstr("camera cam0, frame " + std::to_string(k)),
                                  HasSubstr("corrupt")));
    }
  }
  EXPECT_EQ(corrupt, 1);
  fs::remove(cam2);
  const SessionReader again(folder);
  EXPECT_THAT(InputErrorOf([&] { again.ReadFrame(2, 0); }),
              AllOf(HasSubstr("camera cam2, frame 0"), HasSubstr("missing")));
}

// session info's figures, session check's damaged frames, and export's
// PNGs, which hold the frames exactly.
TEST(SessionTest, InspectSummarizesChecksAndExports) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/true);
  {
    const SessionReader reader(folder);
    const SessionSummary summary = SummarizeSession(reader);
    ASSERT_EQ(summary.cameras.size(), 3u);
    EXPECT_EQ(summary.first_frame, 0);
    EXPECT_EQ(summary.last_frame, 4);
    EXPECT_EQ(summary.cameras[1].frames, 4);
    EXPECT_EQ(summary.cameras[1].dropped, 1);
    EXPECT_EQ(summary.cameras[1].gaps, 1);
    EXPECT_EQ(summary.cameras[0].dropped, 0);
    EXPECT_GT(summary.cameras[0].bytes, 0u);
    EXPECT_GE(summary.bytes, summary.cameras[0].bytes * 3);
    std::int64_t more = -1;
    EXPECT_TRUE(CheckSessionFrames(reader, nullptr, 10, &more).empty());
    EXPECT_EQ(more, 0);

    const fs::path out = temp.path() / "export";
    EXPECT_EQ(ExportFramesAsPng(reader, 1, out, nullptr), 4);
    for (std::size_t k = 0; k < 4; ++k) {
      const int index = static_cast<int>(reader.frames(1)[k].frame_index);
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", index);
      EXPECT_TRUE(Identical(ReadImageFile(out / name, ImageColour::kBgr), reader.ReadFrame(1, k)))
          << name;
      EXPECT_TRUE(
          Identical(ReadImageFile(out / "masks" / name, ImageColour::kGrey), reader.ReadMask(1, k)))
          << name;
    }
    EXPECT_FALSE(fs::exists(out / "000002.png")) << "camera 1 dropped frame 2";
  }
  fs::resize_file(
      folder / "cam2" / "frames-000000.zst",
      static_cast<std::uintmax_t>(IndexFields(folder / "cam2" / "timestamps.csv", 3)[4]));
  const SessionReader reader(folder);
  std::int64_t more = -1;
  const std::vector<std::string> errors = CheckSessionFrames(reader, nullptr, 1, &more);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_THAT(errors[0], HasSubstr("camera cam2, frame 3: image truncated"));
  EXPECT_EQ(more, 3) << "frame 3's mask, frame 4's image and mask";
}

// A damaged index: a location out of range is an error naming the line,
// before anything is allocated or read.
TEST(SessionTest, DamagedIndexNamesTheLine) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/true);
  const fs::path index = folder / "cam1" / "timestamps.csv";
  std::stringstream text;
  text << std::ifstream(index).rdbuf();
  const std::string original = text.str();
  for (const auto& [line, message] : std::vector<std::pair<std::string, std::string>>{
           {"9,0,0,0,0,99999999999,10", "frame_bytes 99999999999 is out of range"},
           {"9,0,0,-1,0,10,10", "chunk -1 is out of range"},
           {"9,0,0,0,0,10,0", "mask_bytes is 0"},
           {"9,0,0,0,0,10", "expected 7 integers"},
       }) {
    std::ofstream(index, std::ios::trunc) << original << line << "\n";
    EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }),
                AllOf(HasSubstr("cam1/timestamps.csv:6"), HasSubstr(message)))
        << line;
  }
}

TEST(SessionTest, CorruptFormatOneSessionsNameTheFile) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, /*finish=*/true, /*format_version=*/1);

  // A truncated frame.
  const fs::path frame = folder / "cam2" / "frames" / "000003.png";
  fs::resize_file(frame, fs::file_size(frame) / 2);
  {
    const SessionReader reader(folder);
    EXPECT_THAT(InputErrorOf([&] { reader.ReadFrame(2, 3); }),
                AllOf(HasSubstr("cam2/frames/000003.png"), HasSubstr("cannot be decoded")));
    fs::remove(frame);
    EXPECT_THAT(InputErrorOf([&] { reader.ReadFrame(2, 3); }),
                AllOf(HasSubstr("cam2/frames/000003.png"), HasSubstr("missing")));
  }

  // A malformed timestamps line.
  {
    std::ofstream(folder / "cam1" / "timestamps.csv", std::ios::app) << "7,abc,9\n";
    EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }),
                AllOf(HasSubstr("cam1/timestamps.csv:6"), HasSubstr("expected 3 integers")));
    std::ofstream(folder / "cam1" / "timestamps.csv", std::ios::trunc)
        << "frame_index,device_timestamp_ns,host_timestamp_ns\n";
  }

  // A missing camera folder.
  fs::rename(folder / "cam1", temp.path() / "cam1-moved");
  EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }),
              HasSubstr("cam1: missing camera folder"));
  fs::rename(temp.path() / "cam1-moved", folder / "cam1");

  // session.yaml without a key, then truncated to nothing useful.
  const fs::path yaml = folder / "session.yaml";
  std::stringstream text;
  text << std::ifstream(yaml).rdbuf();
  std::string without_fps;
  for (std::string line; std::getline(text, line);) {
    if (line.rfind("fps:", 0) != 0) without_fps += line + "\n";
  }
  std::ofstream(yaml, std::ios::trunc) << without_fps;
  EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }),
              AllOf(HasSubstr("session.yaml:1: fps: missing")));
  std::ofstream(yaml, std::ios::trunc) << "format: scanimate-session\nformat_version: [1\n";
  EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }), HasSubstr("session.yaml:3: "));
  // The config reader's classes: a repeated key, a value on its own line,
  // a number beyond a double, an unterminated quote.
  for (const auto& [replace, message] : std::vector<std::pair<std::string, std::string>>{
           {"fps: 25\nfps: 30", "session.yaml:2: fps: appears twice in one map (first on line 1)"},
           {"fps: 1e400", "fps: '1e400' is out of range"},
           {"fps: .nan", "fps: '.nan' is not a finite number"},
           {"rig: \"studio", "rig: unterminated quote"},
       }) {
    std::ofstream(yaml, std::ios::trunc) << replace << "\n" << without_fps;
    EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }), HasSubstr(message)) << replace;
  }
  std::ofstream(yaml, std::ios::trunc) << without_fps << "fps: fast\n";
  const std::string wrong_type = InputErrorOf([&] { SessionReader reader(folder); });
  EXPECT_THAT(wrong_type, HasSubstr("fps: 'fast' is not a number"));
  // The line is the value's own: the last line of the file.
  EXPECT_THAT(
      wrong_type,
      HasSubstr("session.yaml:" +
                std::to_string(std::count(without_fps.begin(), without_fps.end(), '\n') + 1) +
                ": fps"));
  fs::remove(yaml);
  EXPECT_THAT(InputErrorOf([&] { SessionReader reader(folder); }),
              HasSubstr("session.yaml: missing"));
}

TEST(SessionTest, WriterRefusesAnExistingSessionAndBadInfo) {
  TempFolder temp("session");
  const fs::path folder = temp.path() / "session";
  WriteSmallSession(folder, true);
  EXPECT_THAT(InputErrorOf([&] { SessionWriter writer(folder, SmallInfo(false)); }),
              HasSubstr("not empty"));
  SessionInfo bad = SmallInfo(false);
  bad.cameras = {"cam0", "cam0"};
  EXPECT_THAT(InputErrorOf([&] { SessionWriter writer(temp.path() / "other", bad); }),
              HasSubstr("appears twice"));
  bad.cameras = {"../escape"};
  EXPECT_THAT(InputErrorOf([&] { SessionWriter writer(temp.path() / "other", bad); }),
              HasSubstr("not a valid folder name"));
}

[[noreturn]] void WriteForever(const fs::path& folder) {
  SessionInfo info = SmallInfo(true);
  info.width = 320;
  info.height = 240;
  SessionWriter writer(folder, info);
  cv::Mat image(240, 320, CV_8UC3), mask(240, 320, CV_8UC1);
  cv::RNG rng(3);
  for (std::int64_t k = 0;; ++k) {
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    rng.fill(mask, cv::RNG::UNIFORM, 0, 256);
    for (int c = 0; c < 3; ++c) writer.WriteFrame(c, FrameStamp{k, k, k}, image, mask);
  }
}

// A writer killed with SIGKILL at random moments leaves every listed frame
// readable (a real child process, killed a few times at random delays after
// it started listing frames).
TEST(SessionTest, EveryListedFrameSurvivesSigkill) {
  TempFolder temp("session");
  std::mt19937 random(std::random_device{}());
  for (int attempt = 0; attempt < 4; ++attempt) {
    const fs::path folder = temp.path() / ("session" + std::to_string(attempt));
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        WriteForever(folder);
      } catch (...) {
      }
      _exit(1);
    }
    // Kill it once it has listed a frame, after a random delay. The bound is
    // on failure only (a writer that writes nothing); a loaded machine just
    // takes longer.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    const fs::path last_camera_timestamps = folder / "cam2" / "timestamps.csv";
    bool wrote_some = false;
    while (!wrote_some && std::chrono::steady_clock::now() < deadline) {
      std::error_code ec;
      wrote_some =
          fs::exists(last_camera_timestamps, ec) && fs::file_size(last_camera_timestamps, ec) > 120;
      if (!wrote_some) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::this_thread::sleep_for(
        std::chrono::microseconds(std::uniform_int_distribution<int>(0, 150'000)(random)));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status));
    ASSERT_TRUE(wrote_some) << "the writer listed no frames of cam2 within 60 s";

    const SessionReader reader(folder);
    std::size_t frames = 0;
    for (int c = 0; c < reader.num_cameras(); ++c) {
      for (std::size_t k = 0; k < reader.frames(c).size(); ++k) {
        EXPECT_NO_THROW(reader.ReadFrame(c, k)) << folder << " camera " << c << " frame " << k;
        EXPECT_NO_THROW(reader.ReadMask(c, k)) << folder << " camera " << c << " frame " << k;
        ++frames;
      }
    }
    EXPECT_GE(frames, 1u);
  }
}

}  // namespace
}  // namespace scanimate
