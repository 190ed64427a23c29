// replay://: a recorded session played back as a camera.
#include <chrono>
#include <filesystem>
#include <functional>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/acquisition/camera.h"
#include "scanimate/core/session.h"
#include "testing/format_one_session.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::acquisition {
namespace {

using test_support::InputErrorOf;
using test_support::TempFolder;
using ::testing::HasSubstr;

// A bound on failure only: a frame that is due comes at once, so a passing
// test never waits this long, however loaded the machine.
constexpr std::chrono::seconds kBound(30);

// Two cameras, 32x24 BGR; camera 1 drops rig frame 2. Frames are
// `spacing_ms` apart on the host clock.
std::filesystem::path WriteSession(const TempFolder& temp, int spacing_ms) {
  SessionInfo info;
  info.width = 32;
  info.height = 24;
  info.fps = 1000.0 / spacing_ms;
  info.cameras = {"cam0", "cam1"};
  info.start_time_utc = "2026-01-01T00:00:00Z";
  const auto folder = temp.path() / "session";
  SessionWriter writer(folder, info);
  for (int camera = 0; camera < 2; ++camera) {
    for (int k = 0; k < 5; ++k) {
      if (camera == 1 && k == 2) continue;
      FrameStamp stamp{k + 10, 1000000LL * k + 7 * camera,
                       1700000000000000000LL + 1000000LL * spacing_ms * k};
      writer.WriteFrame(camera, stamp, cv::Mat(24, 32, CV_8UC3, cv::Scalar(10 * k, camera, 0)));
    }
  }
  writer.Finish();
  return folder;
}

TEST(ReplayCameraTest, FastReplayDeliversEveryRecordedFrameWithItsStamp) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  const SessionReader session(folder);
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=cam1&rate=fast", 5);
  EXPECT_EQ(camera->Configure({}).status, SettingsResult::Status::kValid);
  EXPECT_EQ(camera->applied().width, 32);
  camera->Start();
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
  std::vector<FrameStamp> stamps;
  CameraFrame frame;
  while (camera->Grab(&frame, kBound) == GrabResult::kFrame) {
    EXPECT_EQ(frame.camera, 5);
    EXPECT_EQ(frame.format, PixelFormat::kBgr8);
    ASSERT_EQ(frame.image.size(), cv::Size(32, 24));
    EXPECT_EQ(frame.image.at<cv::Vec3b>(0, 0)[0], 10 * (frame.stamp.frame_index - 10));
    stamps.push_back(frame.stamp);
  }
  EXPECT_EQ(stamps, session.frames(1));
  EXPECT_EQ(camera->state(), CameraState::kStopped);
  EXPECT_EQ(camera->Grab(&frame, std::chrono::milliseconds(1)), GrabResult::kEnded);
  EXPECT_EQ(camera->statistics().frames, 4);
  EXPECT_EQ(camera->statistics().dropped, 1);  // rig frame 12 was not recorded
}

TEST(ReplayCameraTest, RecordedRateWaitsForTheNextFrame) {
  TempFolder temp("replay");
  // Ten minutes apart: no stall of a loaded machine brings the second frame
  // due within the test.
  const auto folder = WriteSession(temp, 600'000);
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=0", 0);
  camera->Start();
  CameraFrame frame;
  ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);  // the first is due at once
  EXPECT_EQ(frame.stamp.frame_index, 10);
  EXPECT_EQ(camera->Grab(&frame, std::chrono::milliseconds(1)), GrabResult::kTimeout);
  EXPECT_EQ(frame.stamp.frame_index, 10) << "a timed-out Grab leaves the frame alone";
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
}

TEST(ReplayCameraTest, RecordedRateDeliversInOrderAndLoops) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=0&loop=1", 0);
  camera->Start();
  CameraFrame frame;
  for (std::int64_t k = 10; k < 22; ++k) {  // 5 recorded frames, looped past twice
    ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);
    EXPECT_EQ(frame.stamp.frame_index, k);
  }
}

std::int64_t RealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TEST(ReplayCameraTest, EpochMovesEveryStampByTheSameAmount) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  const SessionReader session(folder);
  // The first frame due 1 s from now (started before then: no frame is
  // past), every stamp moved as if the first had gone out at that moment.
  const std::int64_t epoch = RealtimeNs() + 1'000'000'000LL;
  const auto camera =
      OpenCamera("replay://" + folder.string() + "?camera=cam1&epoch=" + std::to_string(epoch), 1);
  camera->Start();
  CameraFrame frame;
  const std::vector<FrameStamp>& recorded = session.frames(1);
  for (const FrameStamp& expected : recorded) {
    ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);
    EXPECT_EQ(frame.stamp.frame_index, expected.frame_index);
    EXPECT_EQ(frame.stamp.host_timestamp_ns,
              epoch + expected.host_timestamp_ns - recorded.front().host_timestamp_ns);
    EXPECT_EQ(frame.stamp.device_timestamp_ns,
              expected.device_timestamp_ns + epoch - recorded.front().host_timestamp_ns);
  }
  EXPECT_EQ(camera->Grab(&frame, kBound), GrabResult::kEnded);
}

TEST(ReplayCameraTest, EpochInTheFutureHoldsTheFirstFrame) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  // An hour ahead: no stall of a loaded machine brings it due in the test.
  const std::int64_t epoch = RealtimeNs() + 3600'000'000'000LL;
  const auto camera =
      OpenCamera("replay://" + folder.string() + "?camera=0&epoch=" + std::to_string(epoch), 0);
  camera->Start();
  CameraFrame frame;
  EXPECT_EQ(camera->Grab(&frame, std::chrono::milliseconds(1)), GrabResult::kTimeout);
}

// A replay started after its epoch (its daemon restarted mid-take) goes on
// from the frame due now, as a camera would; the frames before it are not
// its drops (a daemon before it may have sent them). Frames 10 minutes
// apart: no stall of a loaded machine moves the frame due now.
TEST(ReplayCameraTest, StartedAfterItsEpochItGoesOnFromTheFrameDueNow) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 600'000);
  constexpr std::int64_t kMinuteNs = 60'000'000'000LL;
  // 22 minutes late: frames 10 and 11 (0 and 10 minutes in) are past, 12
  // (20 minutes in) is due, 13 is 8 minutes away.
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=0&epoch=" +
                                     std::to_string(RealtimeNs() - 22 * kMinuteNs),
                                 0);
  camera->Start();
  CameraFrame frame;
  ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);
  EXPECT_EQ(frame.stamp.frame_index, 12);
  EXPECT_EQ(camera->statistics().dropped, 0);
  EXPECT_EQ(camera->Grab(&frame, std::chrono::milliseconds(1)), GrabResult::kTimeout);

  // Looped, 50 + 22 minutes late: the second pass's third frame.
  const auto looped = OpenCamera("replay://" + folder.string() + "?camera=0&loop=1&epoch=" +
                                     std::to_string(RealtimeNs() - 72 * kMinuteNs),
                                 0);
  looped->Start();
  ASSERT_EQ(looped->Grab(&frame, kBound), GrabResult::kFrame);
  EXPECT_EQ(frame.stamp.frame_index, 17);
  EXPECT_EQ(looped->statistics().dropped, 0);

  // Later than the whole take: it has ended.
  const auto over = OpenCamera("replay://" + folder.string() + "?camera=0&epoch=" +
                                   std::to_string(RealtimeNs() - 60 * kMinuteNs),
                               0);
  over->Start();
  EXPECT_EQ(over->Grab(&frame, kBound), GrabResult::kEnded);
  EXPECT_EQ(over->statistics().frames, 0);
}

TEST(ReplayCameraTest, LoopContinuesTheFrameIndices) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=0&rate=fast&loop=1", 0);
  camera->Start();
  CameraFrame frame;
  std::int64_t previous = -1;
  for (int i = 0; i < 12; ++i) {
    ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);
    EXPECT_EQ(frame.stamp.frame_index, previous < 0 ? 10 : previous + 1);
    previous = frame.stamp.frame_index;
  }
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
}

// A listed frame whose PNG is broken stops that camera, saying which file
// and frame; Grab does not throw (the daemon grabbing it must not die).
void ExpectBrokenFrameStopsTheReplay(const std::function<void(const std::filesystem::path&)>& harm,
                                     const std::string& why) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  test_support::RewriteAsFormatOne(folder);  // one frame, one file
  const auto broken = folder / "cam0" / "frames" / "000012.png";
  harm(broken);
  const auto camera = OpenCamera("replay://" + folder.string() + "?camera=cam0&rate=fast", 0);
  camera->Start();
  CameraFrame frame;
  for (int k = 10; k < 12; ++k) {
    ASSERT_EQ(camera->Grab(&frame, kBound), GrabResult::kFrame);
    EXPECT_EQ(frame.stamp.frame_index, k);
  }
  GrabResult result = GrabResult::kFrame;
  EXPECT_NO_THROW(result = camera->Grab(&frame, kBound));
  EXPECT_EQ(result, GrabResult::kLost);
  EXPECT_EQ(frame.stamp.frame_index, 11) << "a failed Grab leaves the frame alone";
  EXPECT_EQ(camera->state(), CameraState::kStopped);
  const CameraStatistics statistics = camera->statistics();
  EXPECT_EQ(statistics.frames, 2);
  EXPECT_EQ(statistics.losses, 1);
  EXPECT_THAT(statistics.last_error, HasSubstr("frame 12"));
  EXPECT_THAT(statistics.last_error, HasSubstr(broken.string()));
  EXPECT_THAT(statistics.last_error, HasSubstr(why));
  EXPECT_EQ(camera->Grab(&frame, std::chrono::milliseconds(1)), GrabResult::kEnded);
}

TEST(ReplayCameraTest, MissingFrameFileStopsTheCameraWithoutThrowing) {
  ExpectBrokenFrameStopsTheReplay([](const auto& png) { std::filesystem::remove(png); }, "missing");
}

TEST(ReplayCameraTest, TruncatedFrameFileStopsTheCameraWithoutThrowing) {
  ExpectBrokenFrameStopsTheReplay([](const auto& png) { std::filesystem::resize_file(png, 40); },
                                  "cannot be decoded");
}

TEST(ReplayCameraTest, BadUrisSayWhat) {
  TempFolder temp("replay");
  const auto folder = WriteSession(temp, 40);
  EXPECT_THAT(InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?camera=cam7", 0); }),
              HasSubstr("no camera found (the session has no camera 'cam7'"));
  EXPECT_THAT(InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?rate=slow", 0); }),
              HasSubstr("'rate' must be 'recorded' or 'fast'"));
  EXPECT_THAT(InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?cam=1", 0); }),
              HasSubstr("unknown query key 'cam'"));
  EXPECT_THAT(
      InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?camera=0&epoch=soon", 0); }),
      HasSubstr("'epoch' must be CLOCK_REALTIME nanoseconds"));
  EXPECT_THAT(
      InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?camera=0&epoch=-5", 0); }),
      HasSubstr("not '-5'"));
  EXPECT_THAT(
      InputErrorOf([&] { OpenCamera("replay://" + folder.string() + "?rate=fast&epoch=5", 0); }),
      HasSubstr("it needs rate=recorded"));
  EXPECT_THAT(InputErrorOf([&] { OpenCamera("replay://" + (temp / "nothing").string(), 0); }),
              HasSubstr("no camera found"));
}

}  // namespace
}  // namespace scanimate::acquisition
