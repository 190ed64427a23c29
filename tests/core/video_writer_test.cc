// VideoWriter (MP4 and MKV through FFmpeg) and the session's FFV1 export,
// which share its FFmpeg plumbing: files read back with OpenCV's
// cv::VideoCapture (FFmpeg's decoders), their frame counts, sizes and pixels.
#include "scanimate/core/video_writer.h"

#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "scanimate/core/session.h"
#include "scanimate/core/session_inspect.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::TempFolder;
using ::testing::HasSubstr;

// A smooth picture with a square moving with k: what a preview looks like to
// an encoder (no per-pixel noise).
cv::Mat Picture(int width, int height, int k) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      bgr.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(40 + 150 * x / width),
                    static_cast<uchar>(60 + 120 * y / height), static_cast<uchar>(90 + 3 * k));
  cv::rectangle(bgr, cv::Rect(10 + 4 * k, 20, 30, 25), cv::Scalar(20, 200, 240), cv::FILLED);
  cv::circle(bgr, cv::Point(width / 2, height / 2 + k), 12, cv::Scalar(230, 40, 60), cv::FILLED);
  return bgr;
}

std::vector<cv::Mat> ReadVideo(const fs::path& file) {
  cv::VideoCapture capture(file.string(), cv::CAP_FFMPEG);
  std::vector<cv::Mat> frames;
  if (!capture.isOpened()) return frames;
  for (cv::Mat frame; capture.read(frame);) frames.push_back(frame.clone());
  return frames;
}

class VideoWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!VideoWriterAvailable()) GTEST_SKIP() << "this build has no FFmpeg (no VideoWriter)";
  }
};

TEST_F(VideoWriterTest, MkvIsLosslessFfv1) {
  TempFolder temp("video_writer");
  const fs::path file = temp / "out.mkv";
  constexpr int kWidth = 161, kHeight = 121;  // odd: FFV1 takes any size
  std::vector<cv::Mat> written;
  {
    VideoWriter video(file, kWidth, kHeight, 25.0);
    EXPECT_EQ(video.codec_name(), "ffv1");
    for (int k = 0; k < 10; ++k) {
      written.push_back(Picture(kWidth, kHeight, k));
      video.Write(written.back());
    }
    video.Close();
    EXPECT_EQ(video.frames_written(), 10);
  }
  const std::vector<cv::Mat> read = ReadVideo(file);
  ASSERT_EQ(read.size(), 10u);
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(read[k].size(), cv::Size(kWidth, kHeight));
    EXPECT_EQ(cv::norm(read[k], written[k], cv::NORM_INF), 0) << "frame " << k;
  }
}

// Both MP4 encoders: the default (libx264 where this FFmpeg has it) and
// FFmpeg's own mpeg4, the fallback.
class Mp4Test : public VideoWriterTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(Mp4Test, ReadsBackCloseToWhatWasWritten) {
  TempFolder temp("video_writer");
  const fs::path file = temp / "out.mp4";
  constexpr int kWidth = 320, kHeight = 240;
  std::vector<cv::Mat> written;
  std::string codec;
  {
    VideoWriter video(file, kWidth, kHeight, 25.0, GetParam());
    codec = video.codec_name();
    if (!GetParam().empty()) {
      EXPECT_EQ(codec, GetParam());
    }
    for (int k = 0; k < 10; ++k) {
      written.push_back(Picture(kWidth, kHeight, k));
      video.Write(written.back());
    }
    video.Close();
  }
  const std::vector<cv::Mat> read = ReadVideo(file);
  ASSERT_EQ(read.size(), 10u) << codec;
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(read[k].size(), cv::Size(kWidth, kHeight));
    EXPECT_GT(cv::PSNR(read[k], written[k]), 30.0) << codec << " frame " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Encoders, Mp4Test, ::testing::Values("", "mpeg4"));

TEST_F(VideoWriterTest, Mp4PadsAnOddSizeToEven) {
  TempFolder temp("video_writer");
  const fs::path file = temp / "odd.mp4";
  std::vector<cv::Mat> written;
  {
    VideoWriter video(file, 161, 121, 30.0);
    for (int k = 0; k < 10; ++k) {
      written.push_back(Picture(161, 121, k));
      video.Write(written.back());
    }
  }  // closed by the destructor
  const std::vector<cv::Mat> read = ReadVideo(file);
  ASSERT_EQ(read.size(), 10u);
  ASSERT_EQ(read[0].size(), cv::Size(162, 122));
  for (int k = 0; k < 10; ++k)
    EXPECT_GT(cv::PSNR(read[k](cv::Rect(0, 0, 161, 121)), written[k]), 30.0) << "frame " << k;
}

TEST_F(VideoWriterTest, RefusesBadFilesAndPictures) {
  TempFolder temp("video_writer");
  EXPECT_THAT(InputErrorOf([&] { VideoWriter(temp / "no" / "such" / "x.mp4", 64, 48, 25.0); }),
              HasSubstr((temp / "no" / "such" / "x.mp4").string()));
  EXPECT_THAT(InputErrorOf([&] { VideoWriter(temp / "x.avi", 64, 48, 25.0); }), HasSubstr("x.avi"));
  EXPECT_THROW(VideoWriter(temp / "x.mp4", 0, 48, 25.0), std::invalid_argument);
  EXPECT_THROW(VideoWriter(temp / "x.mp4", 64, 48, 0.0), std::invalid_argument);
  EXPECT_THROW(VideoWriter(temp / "x.mkv", 64, 48, 25.0, "libx264"), std::invalid_argument);
  VideoWriter video(temp / "x.mp4", 64, 48, 25.0);
  EXPECT_THROW(video.Write(cv::Mat(48, 64, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(video.Write(cv::Mat(40, 64, CV_8UC3, cv::Scalar(0))), std::invalid_argument);
  video.Write(Picture(64, 48, 0));
  video.Close();
  video.Close();  // again: nothing
  EXPECT_THROW(video.Write(Picture(64, 48, 1)), std::logic_error);
  EXPECT_EQ(ReadVideo(temp / "x.mp4").size(), 1u);
}

// The session export (FFV1 of every frame, grey kept grey) on the same
// plumbing: the frames come back exactly, drops and all.
TEST_F(VideoWriterTest, SessionExportIsLosslessForColourAndGrey) {
  if (!VideoExportAvailable()) GTEST_SKIP() << "no video export in this build";
  for (const PixelFormat format : {PixelFormat::kBgr8, PixelFormat::kMono8}) {
    TempFolder temp("video_export");
    SessionInfo info;
    info.width = 96;
    info.height = 64;
    info.pixel_format = format;
    info.cameras = {"cam0"};
    std::vector<cv::Mat> images;
    {
      SessionWriter writer(temp / "session", info);
      for (int k : {0, 1, 2, 4, 5}) {  // frame 3 dropped
        cv::Mat image = Picture(info.width, info.height, k);
        if (format == PixelFormat::kMono8) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
        images.push_back(image);
        writer.WriteFrame(0, FrameStamp{k, 1000 * k, 1000 * k}, image);
      }
      writer.Finish();
    }
    const SessionReader session(temp / "session");
    EXPECT_EQ(ExportFramesAsVideo(session, 0, temp / "cam0.mkv", nullptr), 5);
    const std::vector<cv::Mat> read = ReadVideo(temp / "cam0.mkv");
    ASSERT_EQ(read.size(), 5u) << PixelFormatName(format);
    for (std::size_t k = 0; k < read.size(); ++k) {
      cv::Mat expected = images[k];
      if (format == PixelFormat::kMono8) cv::cvtColor(expected, expected, cv::COLOR_GRAY2BGR);
      EXPECT_EQ(cv::norm(read[k], expected, cv::NORM_INF), 0)
          << PixelFormatName(format) << " frame " << k;
    }
  }
}

}  // namespace
}  // namespace scanimate
