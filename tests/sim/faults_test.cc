#include "scanimate/sim/faults.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "scanimate/core/error.h"
#include "testing/input_error.h"

namespace scanimate::sim {
namespace {

TEST(FaultModelTest, NoFaultsGivesThePerfectClock) {
  const FaultModel model(FaultOptions{}, 8, 25.0);
  for (int c = 0; c < 8; ++c) {
    for (std::int64_t k = 0; k < 100; ++k) {
      const CameraFrameFate fate = model.Fate(c, k);
      ASSERT_TRUE(fate.delivered);
      EXPECT_FALSE(fate.dark);
      EXPECT_EQ(fate.stamp.frame_index, k);
      EXPECT_EQ(fate.stamp.device_timestamp_ns, k * 40'000'000);
      EXPECT_EQ(fate.stamp.host_timestamp_ns, k * 40'000'000 + 4'000'000);
      EXPECT_EQ(fate.light_gain, 1.0);
    }
  }
}

TEST(FaultModelTest, DropsHappenAtTheirRateAndAreDeterministic) {
  FaultOptions options;
  options.cameras.resize(2);
  options.cameras[1].drop_probability = 0.1;
  const FaultModel model(options, 2, 25.0);
  int dropped = 0;
  for (std::int64_t k = 0; k < 10000; ++k) {
    EXPECT_TRUE(model.Fate(0, k).delivered);
    if (!model.Fate(1, k).delivered) ++dropped;
    EXPECT_EQ(model.Fate(1, k).delivered, FaultModel(options, 2, 25.0).Fate(1, k).delivered);
  }
  EXPECT_NEAR(dropped, 1000, 120);
}

TEST(FaultModelTest, ClocksFollowOffsetDriftAndJitterBounds) {
  FaultOptions options = FaultOptions::RandomClocks(8, 3.0, 100.0, 9);
  options.timestamp_jitter_s = 0.01;
  const FaultModel model(options, 8, 25.0);
  double largest_offset = 0;
  for (int c = 0; c < 8; ++c) {
    const CameraFaults& f = model.camera(c);
    EXPECT_LE(std::abs(f.clock_offset_s), 3.0);
    EXPECT_LE(std::abs(f.clock_drift_ppm), 100.0);
    largest_offset = std::max(largest_offset, std::abs(f.clock_offset_s));
    for (std::int64_t k : {0, 1000, 25 * 3600}) {
      const CameraFrameFate fate = model.Fate(c, k);
      const double t = k / 25.0;
      EXPECT_NEAR(fate.stamp.device_timestamp_ns * 1e-9,
                  t * (1 + f.clock_drift_ppm * 1e-6) + f.clock_offset_s, 1e-9);
      EXPECT_LE(std::abs(fate.stamp.host_timestamp_ns * 1e-9 - t - 0.004), 0.01 + 1e-9);
    }
  }
  EXPECT_GT(largest_offset, 1.0);  // offsets of seconds, as the issue asks
}

TEST(FaultModelTest, DarkDisconnectAndLightingWindows) {
  FaultOptions options;
  options.cameras.resize(3);
  options.cameras[1].dark_from_frame = 10;
  options.cameras[1].dark_until_frame = 20;
  options.cameras[2].disconnect_from_frame = 5;
  options.cameras[2].reconnect_at_frame = 8;
  options.lighting_change_frame = 30;
  options.lighting_change_gain = 0.5;
  const FaultModel model(options, 3, 25.0);
  for (std::int64_t k = 0; k < 40; ++k) {
    EXPECT_EQ(model.Fate(1, k).dark, k >= 10 && k < 20) << k;
    EXPECT_EQ(model.Fate(2, k).delivered, !(k >= 5 && k < 8)) << k;
    EXPECT_EQ(model.Fate(0, k).light_gain, k >= 30 ? 0.5 : 1.0) << k;
  }
}

TEST(FaultModelTest, FlickerVariesTheGainWithinItsAmplitude) {
  FaultOptions options;
  options.flicker_amplitude = 0.2;
  const FaultModel model(options, 2, 25.0);
  double lowest = 2, highest = 0;
  for (std::int64_t k = 0; k < 100; ++k) {
    const double gain = model.Fate(0, k).light_gain;
    lowest = std::min(lowest, gain);
    highest = std::max(highest, gain);
  }
  EXPECT_GE(lowest, 0.8 - 1e-12);
  EXPECT_LE(highest, 1.2 + 1e-12);
  EXPECT_GT(highest - lowest, 0.3);
  EXPECT_NE(model.Fate(0, 3).light_gain, model.Fate(1, 3).light_gain);  // each camera its phase
}

TEST(FaultModelTest, InvalidSettingsAreRejectedWithTheReason) {
  FaultOptions options;
  options.cameras.resize(2);
  options.cameras[1].drop_probability = 1.5;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("camera 1: drop_probability"), std::string::npos) << why;
  EXPECT_THROW(FaultModel(options, 2, 25.0), std::invalid_argument);
}

TEST(FaultSpecTest, RangesAndLightingChangeAreParsed) {
  FaultSpec spec;
  spec.drop_rate = 0.1;
  spec.jitter_ms = 2.0;
  spec.dark = {"1:10:20"};
  spec.disconnect = {"3:5"};
  spec.lighting_change = "40:0.5";
  const FaultOptions faults = MakeFaultOptions(spec, 4, 9);
  ASSERT_EQ(faults.cameras.size(), 4u);
  EXPECT_EQ(faults.cameras[0].drop_probability, 0.1);
  EXPECT_DOUBLE_EQ(faults.timestamp_jitter_s, 0.002);
  EXPECT_EQ(faults.cameras[1].dark_from_frame, 10);
  EXPECT_EQ(faults.cameras[1].dark_until_frame, 20);
  EXPECT_EQ(faults.cameras[3].disconnect_from_frame, 5);
  EXPECT_EQ(faults.cameras[3].reconnect_at_frame, -1);  // to the end
  EXPECT_EQ(faults.lighting_change_frame, 40);
  EXPECT_EQ(faults.lighting_change_gain, 0.5);
}

TEST(FaultSpecTest, BadTextIsAnInputErrorNamingTheOption) {
  struct Case {
    FaultSpec spec;
    std::string message;
  };
  std::vector<Case> cases(6);
  cases[0].spec.dark = {"4:0"};
  cases[0].message = "--dark: camera 4 is not in 0..3";
  cases[1].spec.disconnect = {"1:9:3"};
  cases[1].message = "--disconnect: the frame range of '1:9:3' is empty";
  cases[2].spec.dark = {"x:1"};
  cases[2].message = "--dark: 'x' is not a number";
  cases[3].spec.lighting_change = "12";
  cases[3].message = "--lighting-change: expected FRAME:GAIN";
  cases[4].spec.lighting_change = "12:inf";
  cases[4].message = "--lighting-change: 'inf' is not a finite number";
  cases[5].spec.drop_rate = 1.5;
  cases[5].message = "drop_probability must be in [0, 1]";
  for (const Case& c : cases) {
    EXPECT_NE(test_support::InputErrorOf([&] { MakeFaultOptions(c.spec, 4, 1); }).find(c.message),
              std::string::npos)
        << c.message;
  }
}

}  // namespace
}  // namespace scanimate::sim
