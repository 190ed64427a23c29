#include "scanimate/sync/clock_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "scanimate/core/error.h"

namespace scanimate::sync {
namespace {

constexpr double kSecondsPerNs = 1e-9;
// Below this weighted spread of device time (s^2) the slope is not defined
// yet and the model maps with slope 1.
constexpr double kMinSpread = 1e-12;
// Squared a-priori residuals enter the jitter estimate from this many pairs
// on (the first predictions extrapolate a slope fitted on two or three pairs).
constexpr int kResidualWarmup = 8;
// Floor of the jitter variance in the slope's prior weighting (1 us^2).
constexpr double kMinVariance = 1e-12;

}  // namespace

bool ClockModelOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (!(window_samples >= 2)) return fail("clock: window_samples must be at least 2");
  if (min_samples < 2) return fail("clock: min_samples must be at least 2");
  if (!(max_prediction_error_ns > 0))
    return fail("clock: max_prediction_error_ns must be positive");
  if (!(outlier_sigmas > 0)) return fail("clock: outlier_sigmas must be positive");
  if (!(min_outlier_gate_ns >= 0)) return fail("clock: min_outlier_gate_ns must be >= 0");
  if (reset_after_outliers < 1) return fail("clock: reset_after_outliers must be at least 1");
  if (!(prior_drift_ppm > 0)) return fail("clock: prior_drift_ppm must be positive");
  return true;
}

ClockModel::ClockModel(const ClockModelOptions& options) : options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  lambda_ = 1.0 - 1.0 / options.window_samples;
}

void ClockModel::Reset() {
  device_ref_ = host_ref_ = 0;
  weight_ = mean_x_ = mean_y_ = cxx_ = cxy_ = residual_var_ = last_x_ = 0;
  samples_ = 0;
  outlier_run_ = 0;
  ++resets_;
}

double ClockModel::slope() const {
  if (samples_ < kResidualWarmup || cxx_ <= kMinSpread) return 1.0;
  // Least squares with a Gaussian prior on the drift (slope 1 +- prior):
  // over a short span the data say little about the slope, and a slope
  // fitted to a fraction of a second of jittered pairs extrapolates badly.
  const double variance = std::max(residual_var_, kMinVariance);
  const double prior = 1.0 / std::pow(options_.prior_drift_ppm * 1e-6, 2);
  return (cxy_ / variance + prior) / (cxx_ / variance + prior);
}

double ClockModel::Predict(double x) const { return mean_y_ + slope() * (x - mean_x_); }

bool ClockModel::Add(std::int64_t device_ns, std::int64_t host_ns) {
  if (samples_ == 0) {
    device_ref_ = device_ns;
    host_ref_ = host_ns;
    weight_ = 1;
    mean_x_ = mean_y_ = cxx_ = cxy_ = residual_var_ = last_x_ = 0;
    samples_ = 1;
    return true;
  }
  const double x = static_cast<double>(device_ns - device_ref_) * kSecondsPerNs;
  const double y = static_cast<double>(host_ns - host_ref_) * kSecondsPerNs;
  const double residual = y - Predict(x);
  if (converged()) {
    const double gate = std::max(options_.outlier_sigmas * std::sqrt(residual_var_),
                                 options_.min_outlier_gate_ns * kSecondsPerNs);
    if (std::abs(residual) > gate) {
      ++outliers_;
      if (++outlier_run_ >= options_.reset_after_outliers) {
        // The clock jumped: start again from this pair.
        const std::int64_t kept_outliers = outliers_;
        Reset();
        outliers_ = kept_outliers;
        Add(device_ns, host_ns);
      }
      return false;
    }
  }
  outlier_run_ = 0;
  if (samples_ >= kResidualWarmup) {
    const double old = lambda_ * weight_;
    residual_var_ = (old * residual_var_ + residual * residual) / (old + 1);
  }
  // Exponentially weighted Welford update of means and co-moments.
  weight_ = lambda_ * weight_ + 1;
  const double dx = x - mean_x_;
  mean_x_ += dx / weight_;
  const double dy = y - mean_y_;
  mean_y_ += dy / weight_;
  cxx_ = lambda_ * cxx_ + dx * (x - mean_x_);
  cxy_ = lambda_ * cxy_ + dx * (y - mean_y_);
  last_x_ = x;
  ++samples_;
  return true;
}

std::int64_t ClockModel::Map(std::int64_t device_ns) const {
  if (samples_ == 0) return device_ns;
  const double x = static_cast<double>(device_ns - device_ref_) * kSecondsPerNs;
  return host_ref_ + std::llround(Predict(x) * 1e9);
}

std::int64_t ClockModel::Unmap(std::int64_t host_ns) const {
  if (samples_ == 0) return host_ns;
  const double y = static_cast<double>(host_ns - host_ref_) * kSecondsPerNs;
  return device_ref_ + std::llround((mean_x_ + (y - mean_y_) / slope()) * 1e9);
}

bool ClockModel::converged() const {
  return samples_ >= options_.min_samples &&
         prediction_error_ns() <= options_.max_prediction_error_ns;
}

double ClockModel::offset_s() const {
  return static_cast<double>(host_ref_ - device_ref_) * kSecondsPerNs + Predict(last_x_) - last_x_;
}

double ClockModel::drift_ppm() const { return (1.0 / slope() - 1.0) * 1e6; }

double ClockModel::residual_sigma_ns() const { return std::sqrt(residual_var_) * 1e9; }

double ClockModel::prediction_error_ns() const {
  if (samples_ < kResidualWarmup || cxx_ <= kMinSpread)
    return std::numeric_limits<double>::infinity();
  const double dx = last_x_ - mean_x_;
  return std::sqrt(residual_var_ * (1.0 / weight_ + dx * dx / cxx_)) * 1e9;
}

}  // namespace scanimate::sync
