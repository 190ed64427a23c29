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
#include "scanimate/core/error.h"
#include "testing/fake_gv_camera.h"

namespace scanimate::acquisition {
namespace {

using test_support::FakeGvCamera;
using test_support::FindFakeCamera;

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// Every limit below is a bound on failure only: a passing test stops waiting
// as soon as what it waits for happens, so the limits are generous (a loaded
// machine, or one under a sanitizer, may take seconds where an idle one
// takes milliseconds).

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
    if (camera.Grab(frame, 250ms) == GrabResult::kFrame) return true;
  }
  return false;
}

double MeanOfFrames(CameraSource& camera, int n) {
  double sum = 0;
  int got = 0;
  CameraFrame frame;
  // Skip the frames that may have been exposed before the change: the 8
  // stream buffers (CameraSettings::num_buffers), all full when the host is
  // slower than the camera, and one in flight.
  for (int i = 0; i < 9; ++i) GrabWithin(camera, &frame, 20s);
  for (int i = 0; i < n; ++i) {
    if (GrabWithin(camera, &frame, 20s)) sum += cv::mean(frame.image)[0], ++got;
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

  const std::string uri = DiscoverUriContaining(serial, 30s);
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
  // A loss is 5 s without a frame: far beyond any stall of a loaded host at
  // 20 fps, so the one loss counted below is the camera's kill.
  settings.loss_timeout_s = 5.0;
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
    ASSERT_TRUE(GrabWithin(*camera, &frame, 20s)) << camera->statistics().last_error;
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
  const auto lost_by = Clock::now() + 40s;
  while (camera->state() == CameraState::kStreaming && Clock::now() < lost_by) {
    camera->Grab(&frame, 200ms);
  }
  EXPECT_THAT(camera->state(),
              ::testing::AnyOf(CameraState::kDisconnected, CameraState::kReconnecting));
  std::cerr << "loss reported " << seconds_since(killed) << " s after SIGKILL\n";
  const CameraStatistics lost = camera->statistics();
  EXPECT_GE(lost.losses, 1);
  EXPECT_THAT(lost.last_error, ::testing::HasSubstr(uri));
  EXPECT_EQ(camera->Grab(&frame, 300ms), GrabResult::kLost);  // still gone

  // Back: frames flow again, with indices that keep increasing.
  fake.Start();
  const auto restarted = Clock::now();
  ASSERT_TRUE(GrabWithin(*camera, &frame, 40s)) << camera->statistics().last_error;
  std::cerr << "frames again " << seconds_since(restarted) << " s after the restart\n";
  EXPECT_EQ(camera->state(), CameraState::kStreaming);
  EXPECT_GT(frame.stamp.frame_index, last_index);
  EXPECT_GE(camera->statistics().reconnects, 1);
  EXPECT_NEAR(*camera->applied().exposure_us, 20000, 200);  // re-applied on reconnect
  for (int i = 0; i < 5; ++i) {  // and keep flowing: one loss, one reconnection
    ASSERT_TRUE(GrabWithin(*camera, &frame, 20s)) << camera->statistics().last_error;
  }
  EXPECT_EQ(camera->statistics().losses, 1);
  EXPECT_EQ(camera->statistics().reconnects, 1);
  camera->Stop();
  EXPECT_EQ(camera->state(), CameraState::kStopped);
}

// Opens `uri` as soon as the fake camera answers (it takes a moment).
std::unique_ptr<CameraSource> OpenWithin(const std::string& uri, std::chrono::seconds limit) {
  const auto deadline = Clock::now() + limit;
  while (true) {
    try {
      return OpenCamera(uri, 0);
    } catch (const InputError&) {
      if (Clock::now() > deadline) throw;
    }
    std::this_thread::sleep_for(200ms);
  }
}

// How many frames came within `limit`. At 20 fps a working stream gives
// 20 frames in about a second; a stream sent where nobody listens gives
// none (or one, by luck, in 15 s), so `limit` can be generous.
int FramesWithin(CameraSource& camera, int wanted, std::chrono::seconds limit) {
  const auto deadline = Clock::now() + limit;
  CameraFrame frame;
  int got = 0;
  while (got < wanted && Clock::now() < deadline) {
    if (camera.Grab(&frame, 250ms) == GrabResult::kFrame) ++got;
  }
  return got;
}

// Streams `uri` at 20 fps and expects 20 frames within 30 s, and its
// destination to contain `destination`.
void ExpectStreamsTo(const std::string& uri, const std::string& destination) {
  SCOPED_TRACE(uri);
  const auto camera = OpenWithin(uri, 30s);
  CameraSettings settings;
  settings.frame_rate = 20;
  settings.loss_timeout_s = 5;  // so a slow start is not a loss
  EXPECT_NE(camera->Configure(settings).status, SettingsResult::Status::kInvalid);
  camera->Start();
  EXPECT_EQ(FramesWithin(*camera, 20, 30s), 20)
      << camera->statistics().last_error << " (streaming to "
      << camera->statistics().stream_destination << ")";
  EXPECT_THAT(camera->statistics().stream_destination, ::testing::HasSubstr(destination));
  // Every fake camera sits on this host, so its stream comes over loopback,
  // which a packet socket on a NIC would never see.
  EXPECT_THAT(camera->statistics().stream_destination, ::testing::EndsWith("(socket)"));
  EXPECT_EQ(camera->statistics().losses, 0) << camera->statistics().last_error;
  camera->Stop();
}

// Opened by its id with no discovery before (as the acquire daemon does):
// the stream goes to loopback, where the camera is, not to the address of
// whichever interface Aravis heard it answer on.
TEST(AravisFakeGvCameraTest, OpensWithoutDiscoveryAndStreamsToLoopback) {
  const std::string program = FindFakeCamera();
  if (program.empty()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 is not installed (aravis-tools)";
  const std::string serial = "SCL" + std::to_string(getpid() % 100000);
  FakeGvCamera fake(program, serial);
  fake.Start();
  std::this_thread::sleep_for(300ms);
  if (!fake.Running()) {
    GTEST_SKIP() << "the fake camera exited at once (GVCP port 3956 on 127.0.0.1 in use?)";
  }
  ExpectStreamsTo("aravis://Aravis-Fake-" + serial, "lo 127.0.0.1:");
  ExpectStreamsTo("aravis://127.0.0.1?interface=lo", "lo 127.0.0.1:");
}

// A second network interface with an address of its own, made for the test
// and removed after it: a dummy one, or an ifb or an empty bridge where the
// kernel has no dummy module (needs CAP_NET_ADMIN). No traffic leaves the
// host: packets between two of its own addresses go over loopback.
class SecondInterface {
 public:
  SecondInterface() {
    const int id = getpid() % 200 + 20;
    name_ = "scntest" + std::to_string(id);
    address_ = "10.213." + std::to_string(id) + ".1";
    for (const char* type : {"dummy", "ifb", "bridge"}) {
      if (Run("ip link add " + name_ + " type " + type)) {
        exists_ = true;
        break;
      }
    }
    made_ = exists_ && Run("ip addr add " + address_ + "/24 dev " + name_) &&
            Run("ip link set dev " + name_ + " up");
  }
  ~SecondInterface() {
    if (exists_) Run("ip link del " + name_);
  }
  bool made() const { return made_; }
  const std::string& name() const { return name_; }
  const std::string& address() const { return address_; }

 private:
  static bool Run(const std::string& command) {
    return std::system((command + " >/dev/null 2>&1").c_str()) == 0;
  }
  std::string name_, address_;
  bool exists_ = false;
  bool made_ = false;
};

// A host with two interfaces besides loopback's: a camera streams to the
// one it sits on, or to the one the URI names.
TEST(AravisTwoInterfacesTest, EachCameraStreamsToTheInterfaceItSitsOn) {
  const std::string program = FindFakeCamera();
  if (program.empty()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 is not installed (aravis-tools)";
  const SecondInterface dummy;
  if (!dummy.made()) {
    GTEST_SKIP() << "cannot make a second network interface here (needs root or CAP_NET_ADMIN, "
                    "and the dummy, ifb or bridge link type): `ip link add NAME type dummy` failed";
  }
  const std::string serial = "SCD" + std::to_string(getpid() % 100000);
  {  // On the dummy interface: streams there, found by its id or its address.
    FakeGvCamera fake(program, serial, dummy.address());
    fake.Start();
    std::this_thread::sleep_for(300ms);
    ASSERT_TRUE(fake.Running()) << "the fake camera on " << dummy.address() << " exited at once";
    ExpectStreamsTo("aravis://" + dummy.address(), dummy.name() + " " + dummy.address() + ":");
    ExpectStreamsTo("aravis://Aravis-Fake-" + serial, dummy.name() + " " + dummy.address() + ":");
  }
  {  // On loopback with the dummy present: loopback, unless the URI says otherwise.
    FakeGvCamera fake(program, serial);
    fake.Start();
    std::this_thread::sleep_for(300ms);
    if (!fake.Running()) {
      GTEST_SKIP() << "the fake camera exited at once (GVCP port 3956 on 127.0.0.1 in use?)";
    }
    ExpectStreamsTo("aravis://Aravis-Fake-" + serial, "lo 127.0.0.1:");
    ExpectStreamsTo("aravis://Aravis-Fake-" + serial + "?interface=" + dummy.name(),
                    dummy.name() + " " + dummy.address() + ":");
    ExpectStreamsTo("aravis://Aravis-Fake-" + serial + "?stream_address=" + dummy.address(),
                    dummy.name() + " " + dummy.address() + ":");
  }
}

TEST(AravisFakeInterfaceTest, InProcessFakeCameraStreamsAndReportsStatistics) {
  const auto camera = OpenCamera("aravis://Fake_1", 0);
  CameraSettings settings;
  settings.exposure_us = 5000;
  settings.frame_rate = 30;
  settings.loss_timeout_s = 10;  // so no stall of a loaded host counts as a loss
  const SettingsResult result = camera->Configure(settings);
  EXPECT_NE(result.status, SettingsResult::Status::kInvalid) << result.Summary();
  camera->Start();
  CameraFrame frame;
  std::int64_t last = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(GrabWithin(*camera, &frame, 20s)) << camera->statistics().last_error;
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
  settings.loss_timeout_s = 10;  // so no stall of a loaded host counts as a loss
  const SettingsResult result = camera->Configure(settings);
  ASSERT_NE(result.status, SettingsResult::Status::kInvalid) << result.Summary();
  EXPECT_EQ(camera->applied().trigger, TriggerMode::kSoftware);
  camera->Start();
  CameraFrame frame;
  std::int64_t last = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(GrabWithin(*camera, &frame, 20s)) << camera->statistics().last_error;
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
