#include "scanimate/sync/clock_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "scanimate/core/error.h"

namespace scanimate::sync {
namespace {

// A camera clock 2.5 s ahead and 80 ppm fast; host stamps jittered by a
// deterministic +-10 ms saw-tooth-ish sequence.
constexpr double kOffsetS = 2.5, kDriftPpm = 80, kLatencyS = 0.004, kPeriodS = 0.04;

std::int64_t Device(std::int64_t k) {
  return std::llround((k * kPeriodS * (1 + kDriftPpm * 1e-6) + kOffsetS) * 1e9);
}
std::int64_t Jitter(std::int64_t k) { return ((k * 7919) % 2001 - 1000) * 10'000; }  // +-10 ms
std::int64_t Host(std::int64_t k) {
  return std::llround((k * kPeriodS + kLatencyS) * 1e9) + Jitter(k);
}

TEST(ClockModelTest, FitsOffsetAndDriftAndAveragesTheJitterOut) {
  ClockModel model;
  EXPECT_FALSE(model.converged());
  for (std::int64_t k = 0; k < 3000; ++k) ASSERT_TRUE(model.Add(Device(k), Host(k)));
  EXPECT_TRUE(model.converged());
  EXPECT_NEAR(model.drift_ppm(), kDriftPpm, 10);
  // host - device at the newest pair: latency - offset - t * drift.
  const double t = 2999 * kPeriodS;
  EXPECT_NEAR(model.offset_s(), kLatencyS - kOffsetS - t * kDriftPpm * 1e-6, 1e-3);
  EXPECT_NEAR(model.residual_sigma_ns(), 10e6 / std::sqrt(3.0), 1.5e6);
  for (std::int64_t k : {2000, 2500, 2999, 3100}) {
    const double truth = (k * kPeriodS + kLatencyS) * 1e9;
    EXPECT_NEAR(static_cast<double>(model.Map(Device(k))), truth, 1e6) << k;
    EXPECT_NEAR(static_cast<double>(model.Unmap(model.Map(Device(k)))),
                static_cast<double>(Device(k)), 10);
  }
}

TEST(ClockModelTest, ConvergesOnlyWithEnoughPairs) {
  ClockModel model;
  for (std::int64_t k = 0; k < 20; ++k) model.Add(Device(k), Host(k));
  EXPECT_FALSE(model.converged());  // fewer than min_samples
  for (std::int64_t k = 20; k < 200; ++k) model.Add(Device(k), Host(k));
  EXPECT_TRUE(model.converged());
  EXPECT_LE(model.prediction_error_ns(), 2e6);
}

TEST(ClockModelTest, RejectsOutliersAndRestartsAfterAClockJump) {
  ClockModel model;
  for (std::int64_t k = 0; k < 500; ++k) model.Add(Device(k), Host(k));
  const std::int64_t before = model.Map(Device(500));
  EXPECT_FALSE(model.Add(Device(500), Host(500) + 200'000'000));  // a 200 ms host stall
  EXPECT_EQ(model.outliers(), 1);
  EXPECT_EQ(model.Map(Device(500)), before);
  // The camera clock jumps back 1 s and stays there: after the outlier run
  // the model restarts and follows the new clock.
  const std::int64_t jump = -1'000'000'000;
  for (std::int64_t k = 501; k < 1000; ++k) model.Add(Device(k) + jump, Host(k));
  EXPECT_EQ(model.resets(), 1);
  EXPECT_TRUE(model.converged());
  EXPECT_NEAR(static_cast<double>(model.Map(Device(999) + jump)),
              (999 * kPeriodS + kLatencyS) * 1e9, 2e6);
}

TEST(ClockModelTest, MapsBeforeItHasASlope) {
  ClockModel model;
  EXPECT_EQ(model.Map(123), 123);
  model.Add(1'000, 5'000);
  EXPECT_EQ(model.Map(2'000), 6'000);  // slope 1 through the one pair
  EXPECT_FALSE(model.converged());
}

TEST(ClockModelTest, OptionsAreValidated) {
  std::string why;
  EXPECT_TRUE(ClockModelOptions{}.IsValid(&why));
  ClockModelOptions options;
  options.window_samples = 1;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("window_samples"), std::string::npos);
  options = {};
  options.min_samples = 1;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("min_samples"), std::string::npos);
  options = {};
  options.reset_after_outliers = 0;
  EXPECT_THROW(ClockModel{options}, InputError);
}

}  // namespace
}  // namespace scanimate::sync
