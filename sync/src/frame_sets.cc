#include "scanimate/sync/frame_sets.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "scanimate/core/error.h"

namespace scanimate::sync {

bool SyncOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (!(fps > 0 && fps < 10000)) return fail("sync: fps must be in (0, 10000)");
  if (num_cameras < 1 || num_cameras > 1024) return fail("sync: num_cameras must be in [1, 1024]");
  if (!(tolerance_fraction > 0 && tolerance_fraction < 0.5))
    return fail("sync: tolerance_fraction must be in (0, 0.5)");
  if (!(deadline_periods > 0 && deadline_periods <= 1000))
    return fail("sync: deadline_periods must be in (0, 1000]");
  if (!(phase_gain > 0 && phase_gain <= 1)) return fail("sync: phase_gain must be in (0, 1]");
  if (anchor_frames < 0) return fail("sync: anchor_frames must be >= 0");
  return clock.IsValid(why);
}

namespace {

// Per frame, how much of its residual from the grid goes into its camera's
// lag estimate (about 50 frames to settle).
constexpr double kLagGain = 0.02;

struct Timed {
  FrameSetMember member;
  std::int64_t g = 0;  // grouping time, ns
  bool raw = false;    // timed by a raw host timestamp (clock model not converged)
};

struct OpenSet {
  std::vector<std::optional<FrameSetMember>> members;
  std::vector<double> rel;  // per member: grouping time relative to the origin, ns
  int count = 0;
};

}  // namespace

struct FrameSetAssembler::Impl {
  explicit Impl(const SyncOptions& o) : options(o) {
    std::string why;
    if (!o.IsValid(&why)) throw InputError(why);
    nominal_period = 1e9 / o.fps;
    period = nominal_period;
    tolerance = o.tolerance_fraction * nominal_period;
    deadline_ns = std::llround(o.deadline_periods * nominal_period);
    anchor_frames = o.anchor_frames > 0 ? o.anchor_frames : o.num_cameras;
    const int num_models = o.mode == SyncOptions::Mode::kHostTimestamps ? o.num_cameras : 1;
    models.assign(num_models, ClockModel(o.clock));
    lags.assign(o.num_cameras, 0.0);
  }

  bool host_mode() const { return options.mode == SyncOptions::Mode::kHostTimestamps; }

  double GridRel(std::int64_t n) const {
    return anchor_rel + static_cast<double>(n - anchor_n) * period;
  }
  std::int64_t SlotOf(double rel) const {
    return anchor_n + std::llround((rel - anchor_rel) / period);
  }
  std::int64_t NominalHost(std::int64_t n) const {
    const std::int64_t g = origin + std::llround(GridRel(n));
    return host_mode() ? g : models[0].Map(g);
  }
  // The largest slot whose deadline has passed at `now` (approximately: the
  // caller only skips slots that hold no frame).
  std::int64_t LastSlotPastDeadline(std::int64_t now) const {
    const std::int64_t host = now - deadline_ns;
    const std::int64_t g = host_mode() ? host : models[0].Unmap(host);
    const double rel = static_cast<double>(g - origin);
    return anchor_n + static_cast<std::int64_t>(std::floor((rel - anchor_rel) / period));
  }

  void Push(const FrameSetMember& member, std::int64_t now) {
    if (member.camera < 0 || member.camera >= options.num_cameras) {
      throw InputError("sync: frame of camera " + std::to_string(member.camera) + " pushed to a " +
                       std::to_string(options.num_cameras) + "-camera rig");
    }
    ++stats.frames_pushed;
    const FrameStamp& s = member.stamp;
    Timed t{member, 0, false};
    ClockModel& model = models[host_mode() ? member.camera : 0];
    model.Add(s.device_timestamp_ns, s.host_timestamp_ns);  // outliers: counted by the model
    if (host_mode()) {
      t.raw = !model.converged();
      t.g = t.raw ? s.host_timestamp_ns : model.Map(s.device_timestamp_ns);
    } else {
      t.g = s.device_timestamp_ns;
    }
    if (!anchored) {
      if (pending.empty()) first_pending_host = s.host_timestamp_ns;
      pending.push_back(t);
      TryAnchor(now, false);
      return;
    }
    Assign(t);
  }

  void TryAnchor(std::int64_t now, bool force) {
    if (anchored || pending.empty()) return;
    if (!force && static_cast<int>(pending.size()) < anchor_frames &&
        now < first_pending_host + deadline_ns) {
      return;
    }
    // The grid's phase: circular mean of the frames' phases in the period.
    origin = pending.front().g;
    double sum_cos = 0, sum_sin = 0;
    for (const Timed& t : pending) {
      const double angle =
          2 * std::numbers::pi * std::fmod(static_cast<double>(t.g - origin), period) / period;
      sum_cos += std::cos(angle);
      sum_sin += std::sin(angle);
    }
    anchor_rel = std::atan2(sum_sin, sum_cos) / (2 * std::numbers::pi) * period;
    anchor_n = 0;
    std::int64_t first = std::numeric_limits<std::int64_t>::max();
    for (const Timed& t : pending)
      first = std::min(first, SlotOf(static_cast<double>(t.g - origin)));
    anchor_n = -first;  // the first slot is sequence 0
    next_n = 0;
    anchored = true;
    for (const Timed& t : pending) Assign(t);
    pending.clear();
  }

  void Assign(const Timed& t) {
    // Each camera's lag behind the grid (a longer transfer, a constant host
    // delay) is learned from its residuals and taken off, so cameras whose
    // latencies differ (by less than half a period) still meet on the grid.
    const int c = t.member.camera;
    double& lag = lags[c];
    const double rel = static_cast<double>(t.g - origin) - lag;
    const std::int64_t n = SlotOf(rel);
    lag += kLagGain * (rel - GridRel(n));
    const double distance = std::abs(rel - GridRel(n));
    if (!t.raw && distance > tolerance) {
      ++stats.off_grid_frames;
      return;
    }
    if (n < next_n) {
      ++stats.late_frames;
      return;
    }
    OpenSet& set = open[n];
    if (set.members.empty()) {
      set.members.resize(options.num_cameras);
      set.rel.resize(options.num_cameras);
    }
    if (set.members[c]) {
      // Never two frames of one camera in a set: keep the closer one.
      ++stats.duplicate_frames;
      if (distance < std::abs(set.rel[c] - GridRel(n))) {
        set.members[c] = t.member;
        set.rel[c] = rel;
      }
      return;
    }
    set.members[c] = t.member;
    set.rel[c] = rel;
    ++set.count;
  }

  FrameSet Emit(std::int64_t n, OpenSet& set) {
    FrameSet out;
    out.sequence = n;
    out.nominal_host_ns = NominalHost(n);
    out.members = std::move(set.members);
    for (int c = 0; c < options.num_cameras; ++c) {
      if (!out.members[c]) out.missing.push_back(c);
    }
    out.complete = out.missing.empty();
    ++stats.sets_emitted;
    ++(out.complete ? stats.complete_sets : stats.incomplete_sets);
    stats.frames_assigned += set.count;
    // Track the grid: a phase-locked loop on the set's mean residual.
    double residual = 0;
    for (int c = 0; c < options.num_cameras; ++c) {
      if (out.members[c]) residual += set.rel[c] - GridRel(n);
    }
    residual = std::clamp(residual / std::max(set.count, 1), -tolerance, tolerance);
    const double gain = options.phase_gain;
    anchor_rel = GridRel(n) + gain * residual;
    anchor_n = n;
    period = std::clamp(period + gain * gain / 4 * residual, 0.99 * nominal_period,
                        1.01 * nominal_period);
    return out;
  }

  std::vector<FrameSet> Poll(std::int64_t now) {
    std::vector<FrameSet> out;
    TryAnchor(now, false);
    if (!anchored) return out;
    while (true) {
      if (!open.empty() && open.begin()->first == next_n) {
        OpenSet& set = open.begin()->second;
        if (set.count < options.num_cameras && now < NominalHost(next_n) + deadline_ns) break;
        out.push_back(Emit(next_n, set));
        open.erase(open.begin());
        ++next_n;
        continue;
      }
      // No frame for slot next_n: skip it (and any further empty slots) once
      // its deadline has passed.
      const std::int64_t limit =
          open.empty() ? std::numeric_limits<std::int64_t>::max() : open.begin()->first;
      const std::int64_t skip_to = std::min(limit, LastSlotPastDeadline(now) + 1);
      if (skip_to <= next_n) break;
      stats.empty_slots += skip_to - next_n;
      next_n = skip_to;
    }
    return out;
  }

  std::vector<FrameSet> Flush() {
    TryAnchor(0, true);
    std::vector<FrameSet> out;
    for (auto& [n, set] : open) {
      stats.empty_slots += n - next_n;
      out.push_back(Emit(n, set));
      next_n = n + 1;
    }
    open.clear();
    return out;
  }

  SyncOptions options;
  double nominal_period = 0, period = 0, tolerance = 0;
  std::int64_t deadline_ns = 0;
  int anchor_frames = 0;
  std::vector<ClockModel> models;
  std::vector<double> lags;  // per camera, ns
  SyncStatistics stats;
  // Before the grid is anchored.
  bool anchored = false;
  std::vector<Timed> pending;
  std::int64_t first_pending_host = 0;
  // The grid: slot n sits at origin + anchor_rel + (n - anchor_n) * period.
  std::int64_t origin = 0;
  double anchor_rel = 0;
  std::int64_t anchor_n = 0;
  std::int64_t next_n = 0;  // the next slot to emit
  std::map<std::int64_t, OpenSet> open;
};

FrameSetAssembler::FrameSetAssembler(const SyncOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}
FrameSetAssembler::~FrameSetAssembler() = default;
FrameSetAssembler::FrameSetAssembler(FrameSetAssembler&&) noexcept = default;
FrameSetAssembler& FrameSetAssembler::operator=(FrameSetAssembler&&) noexcept = default;

void FrameSetAssembler::Push(const FrameSetMember& member, std::int64_t now_host_ns) {
  impl_->Push(member, now_host_ns);
}
std::vector<FrameSet> FrameSetAssembler::Poll(std::int64_t now_host_ns) {
  return impl_->Poll(now_host_ns);
}
std::vector<FrameSet> FrameSetAssembler::Flush() { return impl_->Flush(); }

SyncStatistics FrameSetAssembler::statistics() const {
  SyncStatistics s = impl_->stats;
  s.period_ns = impl_->period;
  s.clock_outliers = 0;
  for (const ClockModel& m : impl_->models) s.clock_outliers += m.outliers();
  return s;
}
const SyncOptions& FrameSetAssembler::options() const { return impl_->options; }
const ClockModel& FrameSetAssembler::clock(int camera) const {
  if (camera < 0 || camera >= impl_->options.num_cameras)
    throw InputError("sync: no camera " + std::to_string(camera));
  return impl_->models[impl_->host_mode() ? camera : 0];
}

}  // namespace scanimate::sync
