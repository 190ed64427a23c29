// aravis://: against a real GigE Vision peer, Aravis's fake camera
// (arv-fake-gv-camera-0.8) on loopback, and the library's in-process Fake
// interface. Skips, saying why, when the fake camera program is absent.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/acquisition/camera.h"
#include "testing/fake_gv_camera.h"

namespace scanimate::acquisition {
namespace {

using test_support::FakeGvCamera;
using test_support::FindFakeCamera;

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// Discovery, bounded: the fake camera takes a moment to answer.
std::string DiscoverUriContaining(const std::string& serial, std::chrono::seconds limit) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    for (const std::string& uri : DiscoverCameras()) {
      if (uri.find(serial) != std::string::npos) return uri;
    }
    std::this_thread::sleep_for(200ms);
  }
  return "";
}

// Grabs until one frame comes or `limit` passes.
bool GrabWithin(CameraSource& camera, CameraFrame* frame, std::chrono::seconds limit) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    if (camera.Grab(frame, 250ms)) return true;
  }
  return false;
}

double MeanOfFrames(CameraSource& camera, int n) {
  double sum = 0;
  int got = 0;
  CameraFrame frame;
  // Skip a frame or two exposed before the change.
  for (int i = 0; i < 3; ++i) GrabWithin(camera, &frame, 5s);
  for (int i = 0; i < n; ++i) {
    if (GrabWithin(camera, &frame, 5s)) sum += cv::mean(frame.image)[0], ++got;
  }
  return got ? sum / got : -1;
}

TEST(AravisFakeGvCameraTest, DiscoverStreamExposeLoseAndRecover) {
  const std::string program = FindFakeCamera();
  if (program.empty()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 is not installed (aravis-tools)";
  const std::string serial = "SCN" + std::to_string(getpid() % 100000);
  FakeGvCamera fake(program, serial);
  const auto began = Clock::now();
  auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  fake.Start();

  const std::string uri = DiscoverUriContaining(serial, 10s);
  std::cerr << "discovered after " << seconds_since(began) << " s\n";
  if (uri.empty() && !fake.Running()) {
    GTEST_SKIP() << "the fake camera exited at once (GVCP port 3956 on 127.0.0.1 in use?)";
  }
  ASSERT_FALSE(uri.empty()) << "the fake camera " << serial << " was not discovered";
  EXPECT_EQ(uri, "aravis://Aravis-Fake-" + serial);

  const auto camera = OpenCamera(uri, 2);
  CameraSettings settings;
  settings.exposure_us = 2000;
  settings.frame_rate = 20;
  settings.ptp = true;  // the fake camera has no PTP: Adjusted, with a message
  settings.loss_timeout_s = 1.0;
  settings.reconnect_initial_s = 0.2;
  settings.reconnect_max_s = 1.0;
  const SettingsResult result = camera->Configure(settings);
  EXPECT_NE(result.status, SettingsResult::Status::kInvalid) << result.Summary();
  EXPECT_THAT(result.Summary(), ::testing::HasSubstr("ptp"));
  ASSERT_TRUE(camera->applied().exposure_us);
  EXPECT_NEAR(*camera->applied().exposure_us, 2000, 20);
  EXPECT_EQ(camera->applied().pixel_format, "Mono8");

  camera->Start();
  CameraFrame frame;
  std::int64_t last_index = -1, last_device = 0;
  const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count();
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(GrabWithin(*camera, &frame, 5s)) << camera->statistics().last_error;
    EXPECT_EQ(frame.camera, 2);
    EXPECT_EQ(frame.format, PixelFormat::kMono8);
    EXPECT_EQ(frame.image.size(), cv::Size(512, 512));
    EXPECT_GT(frame.stamp.frame_index, last_index);
    EXPECT_GT(frame.stamp.device_timestamp_ns, last_device);
    EXPECT_NEAR(static_cast<double>(frame.stamp.host_timestamp_ns), static_cast<double>(now_ns),
                30e9);
    last_index = frame.stamp.frame_index;
    last_device = frame.stamp.device_timestamp_ns;
  }
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
  EXPECT_GE(camera->statistics().frames, 5);

  // The fake camera's pattern scales with 1 + log10(exposure / 10 ms): a
  // longer exposure is brighter, so the setting reached the camera.
  const double dim = MeanOfFrames(*camera, 3);
  CameraSettings brighter = settings;
  brighter.exposure_us = 20000;
  EXPECT_NE(camera->Configure(brighter).status, SettingsResult::Status::kInvalid);
  EXPECT_NEAR(*camera->applied().exposure_us, 20000, 200);
  const double bright = MeanOfFrames(*camera, 3);
  EXPECT_GT(bright, dim + 20) << "dim " << dim << ", bright " << bright;

  // Lost mid-stream: reported, not thrown.
  fake.Kill();
  const auto killed = Clock::now();
  const auto lost_by = Clock::now() + 15s;
  while (camera->state() == CameraState::kStreaming && Clock::now() < lost_by) {
    camera->Grab(&frame, 200ms);
  }
  EXPECT_THAT(camera->state(),
              ::testing::AnyOf(CameraState::kDisconnected, CameraState::kReconnecting));
  std::cerr << "loss reported " << seconds_since(killed) << " s after SIGKILL\n";
  const CameraStatistics lost = camera->statistics();
  EXPECT_GE(lost.losses, 1);
  EXPECT_THAT(lost.last_error, ::testing::HasSubstr(uri));
  EXPECT_FALSE(camera->Grab(&frame, 300ms));  // still gone

  // Back: frames flow again, with indices that keep increasing.
  fake.Start();
  const auto restarted = Clock::now();
  ASSERT_TRUE(GrabWithin(*camera, &frame, 25s)) << camera->statistics().last_error;
  std::cerr << "frames again " << seconds_since(restarted) << " s after the restart\n";
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
  EXPECT_GT(frame.stamp.frame_index, last_index);
  EXPECT_GE(camera->statistics().reconnects, 1);
  EXPECT_NEAR(*camera->applied().exposure_us, 20000, 200);  // re-applied on reconnect
  for (int i = 0; i < 5; ++i) {  // and keep flowing: one loss, one reconnection
    ASSERT_TRUE(GrabWithin(*camera, &frame, 5s)) << camera->statistics().last_error;
  }
  EXPECT_EQ(camera->statistics().losses, 1);
  EXPECT_EQ(camera->statistics().reconnects, 1);
  camera->Stop();
  EXPECT_EQ(camera->state(), CameraState::kStopped);
}

TEST(AravisFakeInterfaceTest, InProcessFakeCameraStreamsAndReportsStatistics) {
  const auto camera = OpenCamera("aravis://Fake_1", 0);
  CameraSettings settings;
  settings.exposure_us = 5000;
  settings.frame_rate = 30;
  const SettingsResult result = camera->Configure(settings);
  EXPECT_NE(result.status, SettingsResult::Status::kInvalid) << result.Summary();
  camera->Start();
  CameraFrame frame;
  std::int64_t last = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(GrabWithin(*camera, &frame, 5s)) << camera->statistics().last_error;
    EXPECT_GT(frame.stamp.frame_index, last);
    EXPECT_FALSE(frame.image.empty());
    last = frame.stamp.frame_index;
  }
  const CameraStatistics statistics = camera->statistics();
  EXPECT_EQ(statistics.frames, 3);
  EXPECT_EQ(statistics.losses, 0);
  camera->Stop();
}

// Software trigger: configured, and fired by every Grab without error (a
// failed trigger counts as a loss). Aravis's fake camera keeps its frame rate
// whatever the trigger, so the gating itself needs a real camera.
TEST(AravisFakeInterfaceTest, SoftwareTriggerIsSetAndFiredByEveryGrab) {
  const auto camera = OpenCamera("aravis://Fake_1", 0);
  CameraSettings settings;
  settings.frame_rate = 30;
  settings.trigger = TriggerMode::kSoftware;
  const SettingsResult result = camera->Configure(settings);
  ASSERT_NE(result.status, SettingsResult::Status::kInvalid) << result.Summary();
  EXPECT_EQ(camera->applied().trigger, TriggerMode::kSoftware);
  camera->Start();
  CameraFrame frame;
  std::int64_t last = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(GrabWithin(*camera, &frame, 5s)) << camera->statistics().last_error;
    EXPECT_GT(frame.stamp.frame_index, last);
    last = frame.stamp.frame_index;
  }
  EXPECT_EQ(camera->statistics().losses, 0) << camera->statistics().last_error;
  camera->Stop();
}

TEST(AravisSettingsTest, RefusedSettingsComeBackInvalidNotThrown) {
  const auto camera = OpenCamera("aravis://Fake_1", 0);
  CameraSettings settings;
  settings.pixel_format = "YUV422_10bit_nonexistent";
  settings.trigger = TriggerMode::kHardware;
  settings.trigger_line = "Line42";
  const SettingsResult result = camera->Configure(settings);
  EXPECT_EQ(result.status, SettingsResult::Status::kInvalid);
  EXPECT_THAT(result.Summary(), ::testing::HasSubstr("YUV422_10bit_nonexistent is not offered"));
  EXPECT_THAT(result.Summary(), ::testing::HasSubstr("Line42"));
}

}  // namespace
}  // namespace scanimate::acquisition
