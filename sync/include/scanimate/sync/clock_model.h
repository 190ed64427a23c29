#pragma once
// Online model of one camera's clock against the host's: host ≈ a + b·device,
// fitted by exponentially weighted least squares on the (device, host)
// timestamp pairs of its frames, with outlier rejection. The device clock is
// jitter-free but offset and drifting; the host timestamps are on the
// reference clock but jittered by the transfer. Mapping device time through
// the fit gives host time with the jitter averaged out.
#include <cstdint>
#include <string>

namespace scanimate::sync {

struct ClockModelOptions {
  // Effective window of the fit in samples: each new pair weighs 1, older
  // ones decay by (1 - 1/window) per pair, so slow changes of drift are
  // followed. 2000 pairs is 80 s at 25 fps.
  double window_samples = 2000;
  // converged() needs at least this many accepted pairs ...
  int min_samples = 32;
  // ... and an estimated prediction error (1 sigma, at the newest pair) of
  // at most this.
  double max_prediction_error_ns = 2e6;
  // Once converged, a pair whose residual exceeds this many residual sigmas
  // (and at least min_outlier_gate_ns) is rejected as an outlier.
  double outlier_sigmas = 6;
  double min_outlier_gate_ns = 1e6;
  // This many outliers in a row mean the clock jumped (camera reset, PTP
  // re-lock): the fit restarts from the newest pair.
  int reset_after_outliers = 16;
  // Prior on the drift, 1 sigma (ppm): the slope is shrunk towards 1 while
  // the pairs span too little device time to say more. Crystal oscillators
  // are within +-100 ppm.
  double prior_drift_ppm = 200;

  bool IsValid(std::string* why) const;
};

class ClockModel {
 public:
  explicit ClockModel(const ClockModelOptions& options = {});  // throws InputError if invalid

  // Adds one frame's timestamps. Returns false when the pair was rejected as
  // an outlier (it is then not part of the fit).
  bool Add(std::int64_t device_ns, std::int64_t host_ns);

  // Host time of a device time. Before any pair: the device time itself;
  // with fewer than 8 pairs: their mean offset (slope 1).
  std::int64_t Map(std::int64_t device_ns) const;
  // The inverse: device time of a host time.
  std::int64_t Unmap(std::int64_t host_ns) const;

  bool converged() const;
  // host - device at the newest pair, from the fit (seconds).
  double offset_s() const;
  // How much faster the device clock runs than the host's, from the fit
  // (parts per million): 1/b - 1.
  double drift_ppm() const;
  // Slope b (host seconds per device second).
  double slope() const;
  // Residual standard deviation of the accepted pairs (host jitter), ns.
  double residual_sigma_ns() const;
  // Estimated 1-sigma error of Map() at the newest pair, ns.
  double prediction_error_ns() const;
  std::int64_t samples() const { return samples_; }    // accepted since the last reset
  std::int64_t outliers() const { return outliers_; }  // rejected, all time
  std::int64_t resets() const { return resets_; }

  void Reset();

 private:
  double Predict(double x) const;  // seconds relative to the references

  ClockModelOptions options_;
  double lambda_;
  std::int64_t device_ref_ = 0, host_ref_ = 0;  // first pair since reset
  // Exponentially weighted sums (x = device, y = host, seconds from refs).
  double weight_ = 0, mean_x_ = 0, mean_y_ = 0, cxx_ = 0, cxy_ = 0;
  double residual_var_ = 0;  // weighted mean of squared a-priori residuals, s^2
  double last_x_ = 0;
  std::int64_t samples_ = 0, outliers_ = 0, resets_ = 0;
  int outlier_run_ = 0;
  std::int64_t run_device_ = 0, run_host_ = 0;  // first pair of the outlier run
};

}  // namespace scanimate::sync
