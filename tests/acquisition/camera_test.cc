// The backend registry, URI parsing, settings and what each device backend
// says with no device present.
#include "scanimate/acquisition/camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testing/input_error.h"

namespace scanimate::acquisition {
namespace {

using test_support::InputErrorOf;
using ::testing::HasSubstr;

TEST(CameraUriTest, SplitsSchemeTargetAndDecodedQuery) {
  const CameraUri uri = ParseCameraUri("replay:///data/my%20session?camera=cam3&rate=fast");
  EXPECT_EQ(uri.scheme, "replay");
  EXPECT_EQ(uri.target, "/data/my session");
  EXPECT_EQ(uri.Get("camera"), "cam3");
  EXPECT_EQ(uri.Get("rate"), "fast");
  EXPECT_EQ(uri.Get("loop", "0"), "0");
  const CameraUri aravis = ParseCameraUri("aravis://Aravis-Fake-TEST1");
  EXPECT_EQ(aravis.scheme, "aravis");
  EXPECT_EQ(aravis.target, "Aravis-Fake-TEST1");
  EXPECT_TRUE(aravis.query.empty());
  const CameraUri sim = ParseCameraUri("sim://?camera=2&fps=12.5");
  EXPECT_EQ(sim.target, "");
  EXPECT_EQ(sim.GetInt("camera", 0), 2);
  EXPECT_DOUBLE_EQ(sim.GetDouble("fps", 25), 12.5);
}

TEST(CameraUriTest, MalformedUrisNameTheUri) {
  EXPECT_THAT(InputErrorOf([] { ParseCameraUri("/dev/video0"); }),
              HasSubstr("/dev/video0: not a camera URI"));
  EXPECT_THAT(InputErrorOf([] { ParseCameraUri("sim://?camera"); }),
              HasSubstr("malformed query item 'camera'"));
  EXPECT_THAT(InputErrorOf([] { ParseCameraUri("sim://?camera=1&camera=2"); }),
              HasSubstr("'camera' given twice"));
  EXPECT_THAT(InputErrorOf([] { ParseCameraUri("replay:///a%zz"); }),
              HasSubstr("malformed percent escape"));
  EXPECT_THAT(InputErrorOf([] { ParseCameraUri("sim://?fps=fast").GetDouble("fps", 25); }),
              HasSubstr("sim://?fps=fast: query key 'fps' must be a number"));
}

TEST(CameraRegistryTest, KnowsEveryBuiltInSchemeAndRejectsOthers) {
  const auto schemes = CameraBackendSchemes();
  for (const char* scheme : {"aravis", "v4l2", "libcamera", "replay"}) {
    EXPECT_THAT(schemes, ::testing::Contains(scheme));
  }
  const std::string message = InputErrorOf([] { OpenCamera("gopro://1", 0); });
  EXPECT_THAT(message, HasSubstr("gopro://1: unknown camera scheme 'gopro'"));
  EXPECT_THAT(message, HasSubstr("aravis"));
}

// A registered backend is what OpenCamera uses for its scheme.
class NullCamera : public CameraSource {
 public:
  explicit NullCamera(std::string uri) : uri_(std::move(uri)) {}
  std::string uri() const override { return uri_; }
  SettingsResult Configure(const CameraSettings&) override { return {}; }
  CameraSettings applied() const override { return {}; }
  void Start() override {}
  void Stop() override {}
  GrabResult Grab(CameraFrame*, std::chrono::milliseconds) override { return GrabResult::kEnded; }
  CameraState state() const override { return CameraState::kStopped; }
  CameraStatistics statistics() const override { return {}; }

 private:
  std::string uri_;
};

TEST(CameraRegistryTest, RegisteredBackendOpensItsScheme) {
  RegisterCameraBackend({"null",
                         [](const CameraUri& uri, int) -> std::unique_ptr<CameraSource> {
                           return std::make_unique<NullCamera>(uri.text);
                         },
                         nullptr});
  const auto camera = OpenCamera("null://x?y=1", 3);
  ASSERT_NE(camera, nullptr);
  EXPECT_EQ(camera->uri(), "null://x?y=1");
}

TEST(CameraSettingsTest, IsValidNamesTheField) {
  CameraSettings settings;
  std::string why;
  EXPECT_TRUE(settings.IsValid(&why)) << why;
  settings.exposure_us = -1;
  EXPECT_FALSE(settings.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("exposure_us"));
  settings = {};
  settings.width = 640;
  EXPECT_FALSE(settings.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("width and height"));
  settings = {};
  settings.reconnect_max_s = 0.1;
  EXPECT_FALSE(settings.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("reconnect_max_s"));
}

TEST(SettingsResultTest, AdjustedThenInvalidKeepsEveryMessage) {
  SettingsResult result;
  EXPECT_EQ(result.Summary(), "valid");
  result.Adjust("size 641x480 -> 640x480");
  EXPECT_EQ(result.status, SettingsResult::Status::kAdjusted);
  result.Refuse("no trigger");
  result.Adjust("later");
  EXPECT_EQ(result.status, SettingsResult::Status::kInvalid);
  EXPECT_EQ(result.Summary(), "invalid: size 641x480 -> 640x480; no trigger; later");
}

TEST(NoDeviceTest, V4l2SaysNoCameraFoundPlainly) {
  EXPECT_EQ(InputErrorOf([] { OpenCamera("v4l2:///dev/video97", 0); }),
            "v4l2:///dev/video97: no camera found (no such device)");
  EXPECT_THAT(InputErrorOf([] { OpenCamera("v4l2://video0", 0); }),
              HasSubstr("expected v4l2:///dev/videoN"));
}

TEST(NoDeviceTest, LibcameraSaysNoCameraFoundPlainly) {
  const std::string message = InputErrorOf([] { OpenCamera("libcamera://no-such-sensor", 0); });
  EXPECT_THAT(message, HasSubstr("libcamera://no-such-sensor: no camera found ("));
}

TEST(NoDeviceTest, AravisSaysNoCameraFoundPlainly) {
  const std::string message = InputErrorOf([] { OpenCamera("aravis://No-Such-Camera-XYZ", 0); });
  EXPECT_THAT(message, HasSubstr("aravis://No-Such-Camera-XYZ: no camera found ("));
}

TEST(NoDeviceTest, AravisRefusesBadStreamKeys) {
  EXPECT_THAT(InputErrorOf([] { OpenCamera("aravis://Fake_1?colour=red", 0); }),
              HasSubstr("unknown query key 'colour' (interface, stream_address)"));
  EXPECT_THAT(
      InputErrorOf([] { OpenCamera("aravis://Fake_1?interface=lo&stream_address=1.2.3.4", 0); }),
      HasSubstr("not both"));
  EXPECT_THAT(InputErrorOf([] { OpenCamera("aravis://127.0.0.1?interface=no-such-nic", 0); }),
              HasSubstr("query key 'interface': this host has no interface 'no-such-nic'"));
  EXPECT_THAT(InputErrorOf([] { OpenCamera("aravis://127.0.0.1?stream_address=203.0.113.9", 0); }),
              HasSubstr("203.0.113.9 is not an address of this host"));
}

TEST(NoDeviceTest, DiscoveryListsOnlyUrisOfKnownSchemes) {
  for (const std::string& uri : DiscoverCameras()) {
    const CameraUri parsed = ParseCameraUri(uri);
    EXPECT_THAT(parsed.scheme, ::testing::AnyOf("aravis", "v4l2", "libcamera")) << uri;
  }
}

// sim:// lives in sim/ (sim_camera): acquisition alone does not know it,
// and a program registers it explicitly.
TEST(CameraRegistryTest, AcquisitionAloneHasNoSimulatedCamera) {
  EXPECT_THAT(CameraBackendSchemes(), ::testing::Not(::testing::Contains("sim")));
  EXPECT_THAT(InputErrorOf([] { OpenCamera("sim://?camera=0", 0); }),
              HasSubstr("unknown camera scheme 'sim'"));
}

TEST(CameraNamesTest, StatesAndTriggers) {
  EXPECT_EQ(CameraStateName(CameraState::kReconnecting), "reconnecting");
  EXPECT_EQ(CameraStateName(CameraState::kDisconnected), "disconnected");
  EXPECT_EQ(TriggerModeName(TriggerMode::kSoftware), "software");
  EXPECT_EQ(GrabResultName(GrabResult::kTimeout), "timeout");
  EXPECT_EQ(GrabResultName(GrabResult::kLost), "lost");
}

}  // namespace
}  // namespace scanimate::acquisition
