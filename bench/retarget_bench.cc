// Retarget benchmark (issue 12): the direct (paper) method against the fast
// one, per frame, on
//   tubes    generated tubes driven by a waving chain (20 K, 80 K, 330 K);
//   sizes    scans from `scanimate scan` (short_heavy at about 100 K, 300 K
//            and 450 K triangles, MakeHuman heavy_male after two Loop steps)
//            with the scan tool's default 96 markers, driven by the posed
//            template of a simulated session of the CMU walk at 25 fps;
//   markers  the 300 K scan with 16 and 200 markers;
//   clips    the 300 K scan, 96 markers, under the other CMU clips and the
//            generated walk at 25 fps, and the CMU walk at its 120 fps;
//   truth    simulated performers (generated tall_slim, MakeHuman
//            slim_female) retargeted onto their own rest body and compared
//            with their true posed body (performer_poses.pc2), with position
//            constraints off (the paper) and on.
// Inputs are made through the libraries as `scanimate sim` and `scanimate
// scan` make them and cached (retarget_workload.h). Prints a table per case
// and, as the last line on standard output, one JSON object of arrays, one
// entry per case. Never fails on time.
//
//   bench_retarget [--quick] [--groups LIST] [--match TEXT] [--frames N]
//                  [--cache DIR] [--picture FILE]      (--help for all)
//
// --quick: only the 20 K-triangle tube, 30 frames (the smoke test).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "bench_cli.h"
#include "retarget_picture.h"
#include "retarget_workload.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh.h"
#include "scanimate/core/output_location.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::retarget::bench {
namespace {

namespace fs = std::filesystem;
using ::scanimate::bench::JsonArray;
using ::scanimate::bench::JsonNumber;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

const char* ConstraintsName(PositionConstraints c) {
  return c == PositionConstraints::kNone ? "none" : "markers";
}

// ------------------------------------------------------------- the cases --

// What a case is made of, before anything is built (so that --groups and
// --match pick cases without generating the others' inputs).
struct CaseSpec {
  std::string group;  // tubes, sizes, markers, clips, truth
  std::string name;
  int tube_triangles = 0;  // tubes only
  SessionSpec session;     // the others: the motion (and, for truth, the target)
  ScanSpec scan;           // sizes, markers, clips: the target
  int markers = 96;
  PositionConstraints constraints = RetargetOptions().constraints;
};

struct BenchCase {
  Mesh target;
  Mesh template_reference;
  Correspondences correspondences;
  std::vector<Vertices> posed_template;  // one per frame, in order
  std::vector<Vertices> truth;           // truth cases: the true target per frame
};

constexpr const char* kHeadlineClip = "12_03_walk";
const std::vector<std::string> kGroups = {"tubes", "sizes", "markers", "clips", "truth"};

std::string Thousands(int triangles) { return std::to_string((triangles + 500) / 1000) + "K"; }

std::string ScanCaseName(const ScanSpec& scan, int markers, const SessionSpec& session) {
  const std::string body =
      scan.performer.rfind("makehuman:", 0) == 0
          ? scan.performer + " Loop " + std::to_string(scan.makehuman_subdivisions)
          : scan.performer + " " + Thousands(scan.triangles);
  return "scan " + body + ", " + std::to_string(markers) + " markers, " + session.clip + " " +
         std::to_string(static_cast<int>(session.fps)) + " fps";
}

std::vector<CaseSpec> AllCases(bool quick, PositionConstraints constraints) {
  std::vector<CaseSpec> cases;
  const std::vector<int> tubes =
      quick ? std::vector<int>{20000} : std::vector<int>{20000, 80000, 330000};
  for (const int size : tubes) {
    CaseSpec c;
    c.group = "tubes";
    c.name = "tube " + Thousands(size);
    c.tube_triangles = size;
    c.constraints = constraints;
    cases.push_back(c);
  }
  if (quick) return cases;

  auto scan_case = [&](const std::string& group, const ScanSpec& scan, int markers,
                       const std::string& clip, double fps) {
    CaseSpec c;
    c.group = group;
    c.scan = scan;
    c.markers = markers;
    c.session.clip = clip;
    c.session.fps = fps;
    c.session.performer_meshes = fps == 25;  // the 25 fps sessions serve the truth cases too
    c.constraints = constraints;
    c.name = ScanCaseName(scan, markers, c.session);
    cases.push_back(c);
  };
  const ScanSpec scan_300k;  // the defaults: short_heavy, 300 K triangles
  for (const int triangles : {100000, 300000, 450000}) {
    ScanSpec scan;
    scan.triangles = triangles;
    scan_case("sizes", scan, 96, kHeadlineClip, 25);
  }
  ScanSpec makehuman;
  makehuman.performer = "makehuman:heavy_male";
  makehuman.makehuman_subdivisions = 2;
  scan_case("sizes", makehuman, 96, kHeadlineClip, 25);
  for (const int markers : {16, 200}) scan_case("markers", scan_300k, markers, kHeadlineClip, 25);
  for (const char* clip : {"131_01_start_walk_stop", "60_10_salsa", "walk"})
    scan_case("clips", scan_300k, 96, clip, 25);
  scan_case("clips", scan_300k, 96, kHeadlineClip, 120);

  // Truth: each performer onto its own rest body, both constraint modes.
  struct Truth {
    const char* performer;
    const char* clip;
  };
  for (const Truth& t :
       {Truth{"tall_slim", "12_03_walk"}, Truth{"tall_slim", "131_01_start_walk_stop"},
        Truth{"tall_slim", "60_10_salsa"}, Truth{"makehuman:slim_female", "12_03_walk"}}) {
    for (const PositionConstraints mode :
         {PositionConstraints::kNone, PositionConstraints::kMarkers}) {
      CaseSpec c;
      c.group = "truth";
      c.session.performer = t.performer;
      c.session.clip = t.clip;
      c.constraints = mode;
      c.name = std::string("truth ") + t.performer + ", " + t.clip + " 25 fps, constraints " +
               ConstraintsName(mode);
      cases.push_back(c);
    }
  }
  return cases;
}

// Generated case: a 6-segment chain template waving over one tube target of
// a larger radius and the same length.
BenchCase MakeTubeCase(int target_triangles, int frames) {
  const int segments = 6, rings = 6, around = 16;
  const double segment_length = 0.2, template_radius = 0.05, target_radius = 0.08;
  const sim::ChainTemplate chain =
      sim::MakeChainTemplate(segments, segment_length, template_radius, rings, around);

  BenchCase c;
  c.template_reference = chain.mesh;
  c.target = sim::MakeTubeWithTriangles(target_radius, segments * segment_length, target_triangles);
  c.correspondences = NearestTriangleCorrespondences(c.template_reference, c.target,
                                                     sim::ChainMarkerTriangles(chain, 8));
  const std::vector<sim::ChainPose> motion =
      sim::GenerateChainMotion(segments, frames, /*fps=*/30, /*max_angle_rad=*/0.5, /*seed=*/1);
  c.posed_template.reserve(frames);
  for (const sim::ChainPose& pose : motion) c.posed_template.push_back(sim::PoseChain(chain, pose));
  return c;
}

// Loads each take and scan once per run (several cases share them).
class Inputs {
 public:
  Inputs(fs::path cache, int frames) : cache_(std::move(cache)), frames_(frames) {}

  BenchCase Build(const CaseSpec& spec) {
    if (spec.group == "tubes") return MakeTubeCase(spec.tube_triangles, frames_);
    const SimulatedTake& take = Take(spec.session);
    BenchCase c;
    c.template_reference = take.template_reference;
    c.posed_template = take.template_poses;
    if (spec.group == "truth") {
      const LabelledScan own{take.performer_rest, take.performer_labels};
      c.target = take.performer_rest;
      c.correspondences =
          SuggestMarkers(take.template_reference, take.template_labels, own, spec.markers);
      c.truth = take.performer_poses;
    } else {
      const LabelledScan& scan = Scan(spec.scan);
      c.target = scan.mesh;
      c.correspondences =
          SuggestMarkers(take.template_reference, take.template_labels, scan, spec.markers);
    }
    return c;
  }

  const SimulatedTake& Take(const SessionSpec& spec) {
    auto it = takes_.find(spec.Name());
    if (it == takes_.end()) it = takes_.emplace(spec.Name(), LoadTake(cache_, spec, frames_)).first;
    return it->second;
  }

 private:
  const LabelledScan& Scan(const ScanSpec& spec) {
    auto it = scans_.find(spec.Name());
    if (it == scans_.end()) it = scans_.emplace(spec.Name(), LoadScan(cache_, spec)).first;
    return it->second;
  }

  fs::path cache_;
  int frames_;
  std::map<std::string, SimulatedTake> takes_;
  std::map<std::string, LabelledScan> scans_;
};

// ------------------------------------------------------------- measuring --

struct TruthError {
  double mean_mm = NAN, p95_mm = NAN, max_mm = NAN, feet_mean_mm = NAN;
  double volume_change_pct = NAN;  // the largest |change| over frames, signed; NaN if not closed
  double truth_volume_change_pct = NAN;  // the same of the truth (skinning changes it too)
};

struct CaseResult {
  std::string name;
  std::string constraints;
  int triangles = 0;
  int vertices = 0;
  int markers = 0;
  double fast_median_ms = 0, fast_p95_ms = 0;
  double direct_median_ms = 0, direct_p95_ms = 0;
  double max_deviation = 0;  // max over frames and vertices, / target bbox diagonal
  double factor_ms = 0;      // fast retargeter's analysis + factorisation
  double direct_setup_s = 0, fast_setup_s = 0;
  double peak_rss_mb = NAN;
  std::string ordering;
  std::string orderings_tried;
  std::string strategy, strategy_reason;  // the fast method's per-frame choice at set-up
  int attached_vertices = 0;              // constrained target vertices (constraints on)
  double float_solve_error = 0;
  bool harmonic_basis = false;
  RetargetFrameTimings fast_phases, direct_phases;  // medians per phase
  double fast_solves_per_frame = 0;
  double fast_one_thread_median_ms = NAN;  // --one-thread: what the second core gives
  TruthError truth;
};

// Median of each phase over the timed frames.
RetargetFrameTimings MedianPhases(const std::vector<RetargetFrameTimings>& frames) {
  auto median = [&](double RetargetFrameTimings::*field) {
    std::vector<double> values;
    values.reserve(frames.size());
    for (const auto& f : frames) values.push_back(f.*field);
    std::sort(values.begin(), values.end());
    return values.empty() ? 0.0 : values[values.size() / 2];
  };
  RetargetFrameTimings m;
  m.rotations_ms = median(&RetargetFrameTimings::rotations_ms);
  m.harmonic_ms = median(&RetargetFrameTimings::harmonic_ms);
  m.assembly_ms = median(&RetargetFrameTimings::assembly_ms);
  m.poisson_ms = median(&RetargetFrameTimings::poisson_ms);
  m.output_ms = median(&RetargetFrameTimings::output_ms);
  return m;
}

// Linear-interpolated percentile of unsorted samples (p in [0, 1]).
double Percentile(std::vector<double> samples, double p) {
  if (samples.empty()) return NAN;
  std::sort(samples.begin(), samples.end());
  const double rank = p * static_cast<double>(samples.size() - 1);
  const std::size_t low = static_cast<std::size_t>(rank);
  const std::size_t high = std::min(low + 1, samples.size() - 1);
  return samples[low] + (rank - static_cast<double>(low)) * (samples[high] - samples[low]);
}

// Peak resident memory since the last ResetPeakRss, MB (Linux: VmHWM).
void ResetPeakRss() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";  // resets the peak resident set size to the current one
}

double PeakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;  // kB
  }
  return NAN;
}

// Every edge in exactly two triangles, once each way: a closed, consistently
// oriented surface, whose volume means something.
bool IsClosed(const Triangles& F) {
  std::unordered_map<std::uint64_t, int> directed;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = static_cast<std::uint32_t>(F(f, k));
      const std::uint64_t b = static_cast<std::uint32_t>(F(f, (k + 1) % 3));
      if (++directed[a << 32 | b] > 1) return false;
    }
  }
  for (const auto& [edge, count] : directed) {
    if (!directed.count((edge & 0xffffffffu) << 32 | edge >> 32)) return false;
  }
  return true;
}

double Volume(const Vertices& V, const Triangles& F) {
  double six_volume = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

// Accumulates the error of the output against the truth over frames.
class TruthScore {
 public:
  explicit TruthScore(const Mesh& rest) : F_(rest.F), closed_(IsClosed(rest.F)) {
    for (Eigen::Index v = 0; v < rest.V.rows(); ++v) {
      if (rest.V(v, 1) < 0.10) feet_.push_back(v);  // the feet (and ankles) at rest
    }
    if (closed_) rest_volume_ = Volume(rest.V, rest.F);
  }

  void Add(const Vertices& output, const Vertices& truth) {
    const Eigen::VectorXd error = 1e3 * (output - truth).rowwise().norm();
    errors_.insert(errors_.end(), error.data(), error.data() + error.size());
    for (const Eigen::Index v : feet_) feet_sum_ += error(v);
    feet_count_ += feet_.size();
    if (closed_) {
      auto keep_largest = [&](const Vertices& V, double* largest) {
        const double change = 100.0 * (Volume(V, F_) / rest_volume_ - 1.0);
        if (!(std::abs(change) <= std::abs(*largest))) *largest = change;
      };
      keep_largest(output, &volume_change_);
      keep_largest(truth, &truth_volume_change_);
    }
  }

  TruthError Result() const {
    TruthError r;
    if (errors_.empty()) return r;
    double sum = 0, max = 0;
    for (const double e : errors_) sum += e, max = std::max(max, e);
    r.mean_mm = sum / static_cast<double>(errors_.size());
    r.max_mm = max;
    std::vector<double> sorted = errors_;
    const std::size_t k = static_cast<std::size_t>(0.95 * static_cast<double>(sorted.size() - 1));
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    r.p95_mm = sorted[k];
    if (feet_count_ > 0) r.feet_mean_mm = feet_sum_ / static_cast<double>(feet_count_);
    if (closed_) {
      r.volume_change_pct = volume_change_;
      r.truth_volume_change_pct = truth_volume_change_;
    }
    return r;
  }

 private:
  Triangles F_;
  bool closed_;
  double rest_volume_ = 0;
  double volume_change_ = 0, truth_volume_change_ = 0;
  std::vector<Eigen::Index> feet_;
  std::vector<double> errors_;  // mm, every vertex of every frame
  double feet_sum_ = 0;
  std::size_t feet_count_ = 0;
};

CaseResult RunCase(const CaseSpec& spec, const BenchCase& c, bool one_thread_too) {
  CaseResult result;
  result.name = spec.name;
  result.constraints = ConstraintsName(spec.constraints);
  result.triangles = static_cast<int>(c.target.F.rows());
  result.vertices = static_cast<int>(c.target.V.rows());
  result.markers = static_cast<int>(c.correspondences.pairs.size());
  std::fprintf(stderr, "[%s] %d target vertices, %d triangles, %d markers, %zu frames\n",
               spec.name.c_str(), result.vertices, result.triangles, result.markers,
               c.posed_template.size());

  RetargetOptions direct_options;
  direct_options.method = RetargetMethod::kDirect;
  direct_options.constraints = spec.constraints;
  RetargetOptions fast_options = direct_options;
  fast_options.method = RetargetMethod::kFast;

  ResetPeakRss();
  Clock::time_point start = Clock::now();
  Retargeter direct(c.target, c.template_reference, c.correspondences, direct_options);
  result.direct_setup_s = SecondsSince(start);
  std::fprintf(stderr, "[%s] direct set up in %.2f s\n", spec.name.c_str(), result.direct_setup_s);
  start = Clock::now();
  Retargeter fast(c.target, c.template_reference, c.correspondences, fast_options);
  result.fast_setup_s = SecondsSince(start);
  std::fprintf(stderr, "[%s] fast set up in %.2f s\n", spec.name.c_str(), result.fast_setup_s);

  const RetargetSetupSummary& summary = fast.setup_summary();
  result.factor_ms = 1e3 * summary.factor_seconds;
  result.ordering = summary.ordering;
  result.orderings_tried = summary.orderings_tried;
  result.float_solve_error = summary.float_solve_error;
  result.harmonic_basis = summary.harmonic_basis;
  result.strategy = summary.frame_strategy;
  result.strategy_reason = summary.frame_strategy_reason;
  result.attached_vertices = summary.attached_vertices;

  // Frames in order through both (sign consistency and the fast method's
  // warm start depend on it); the first two are warm-up, untimed.
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  const int warm_up = 2;
  std::vector<double> direct_ms, fast_ms;
  std::vector<RetargetFrameTimings> direct_phases, fast_phases;
  int fast_solves = 0;
  Vertices direct_out, fast_out;
  std::optional<TruthScore> score;
  if (!c.truth.empty()) score.emplace(c.target);
  const int frames = static_cast<int>(c.posed_template.size());
  for (int i = 0; i < frames; ++i) {
    start = Clock::now();
    direct.Deform(c.posed_template[i], &direct_out);
    const double direct_frame_ms = 1e3 * SecondsSince(start);
    start = Clock::now();
    fast.Deform(c.posed_template[i], &fast_out);
    const double fast_frame_ms = 1e3 * SecondsSince(start);
    if (i >= warm_up) {
      direct_ms.push_back(direct_frame_ms);
      fast_ms.push_back(fast_frame_ms);
      direct_phases.push_back(direct.last_frame_timings());
      fast_phases.push_back(fast.last_frame_timings());
      fast_solves += fast.last_frame_timings().poisson_solves;
    }
    const double deviation = (fast_out - direct_out).rowwise().norm().maxCoeff() / diagonal;
    result.max_deviation = std::max(result.max_deviation, deviation);
    if (score && i < static_cast<int>(c.truth.size())) score->Add(fast_out, c.truth[i]);
    if ((i + 1) % 20 == 0 || i + 1 == frames) {
      std::fprintf(stderr, "[%s] frame %d/%d: direct %.1f ms, fast %.1f ms, deviation %.2e\n",
                   spec.name.c_str(), i + 1, frames, direct_frame_ms, fast_frame_ms, deviation);
    }
  }
  result.peak_rss_mb = PeakRssMb();
  result.fast_median_ms = Percentile(fast_ms, 0.5);
  result.fast_p95_ms = Percentile(fast_ms, 0.95);
  result.direct_median_ms = Percentile(direct_ms, 0.5);
  result.direct_p95_ms = Percentile(direct_ms, 0.95);
  result.direct_phases = MedianPhases(direct_phases);
  result.fast_phases = MedianPhases(fast_phases);
  result.fast_solves_per_frame =
      fast_ms.empty() ? 0 : static_cast<double>(fast_solves) / static_cast<double>(fast_ms.size());
  if (score) result.truth = score->Result();

  if (one_thread_too) {
    RetargetOptions one_thread = fast_options;
    one_thread.num_threads = 1;
    Retargeter fast_serial(c.target, c.template_reference, c.correspondences, one_thread);
    std::vector<double> serial_ms;
    for (int i = 0; i < frames; ++i) {
      start = Clock::now();
      fast_serial.Deform(c.posed_template[i], &fast_out);
      if (i >= warm_up) serial_ms.push_back(1e3 * SecondsSince(start));
    }
    result.fast_one_thread_median_ms = Percentile(serial_ms, 0.5);
  }
  return result;
}

void PrintTable(const CaseResult& r) {
  const double ratio = r.fast_median_ms > 0 ? r.direct_median_ms / r.fast_median_ms : 0;
  std::printf("== %s ==\n", r.name.c_str());
  std::printf(
      "  target           %d triangles, %d vertices, %d markers, constraints %s (%d vertices "
      "attached)\n",
      r.triangles, r.vertices, r.markers, r.constraints.c_str(), r.attached_vertices);
  std::printf("  fast strategy    %s: %s\n", r.strategy.c_str(), r.strategy_reason.c_str());
  std::printf("  fast   per frame median %8.2f ms   p95 %8.2f ms\n", r.fast_median_ms,
              r.fast_p95_ms);
  std::printf("  direct per frame median %8.2f ms   p95 %8.2f ms\n", r.direct_median_ms,
              r.direct_p95_ms);
  std::printf("  ratio (direct / fast median)  %.2f\n", ratio);
  std::printf("  max deviation fast vs direct  %.3e of the bbox diagonal\n", r.max_deviation);
  std::printf("  factor           %.1f ms, %s chosen (tried: %s)\n", r.factor_ms,
              r.ordering.c_str(), r.orderings_tried.c_str());
  std::printf("  set up           direct %.2f s, fast %.2f s; peak memory %.0f MB\n",
              r.direct_setup_s, r.fast_setup_s, r.peak_rss_mb);
  auto phases = [](const char* name, const RetargetFrameTimings& t) {
    std::printf(
        "  %-7s phases   rotations %.2f  harmonic %.2f  assembly %.2f  poisson %.2f  "
        "output %.2f ms (medians)\n",
        name, t.rotations_ms, t.harmonic_ms, t.assembly_ms, t.poisson_ms, t.output_ms);
  };
  phases("direct", r.direct_phases);
  phases("fast", r.fast_phases);
  std::printf(
      "  fast             %s harmonic basis; float solve relative error %.2e; "
      "%.2f Poisson solves per frame\n",
      r.harmonic_basis ? "with" : "without", r.float_solve_error, r.fast_solves_per_frame);
  if (std::isfinite(r.fast_one_thread_median_ms)) {
    std::printf("  fast, one thread median %8.2f ms (parallel speed-up %.2f)\n",
                r.fast_one_thread_median_ms, r.fast_one_thread_median_ms / r.fast_median_ms);
  }
  if (std::isfinite(r.truth.mean_mm)) {
    std::printf(
        "  against truth    mean %.1f mm, p95 %.1f mm, max %.1f mm; feet mean %.1f mm; "
        "volume change %+.2f %% (the truth's own %+.2f %%)\n",
        r.truth.mean_mm, r.truth.p95_mm, r.truth.max_mm, r.truth.feet_mean_mm,
        r.truth.volume_change_pct, r.truth.truth_volume_change_pct);
  }
  std::fflush(stdout);
}

void PrintJson(const std::vector<CaseResult>& results) {
  auto quoted = [](const std::string& text) {
    std::string out = "\"";
    for (const char ch : text) {
      if (ch == '"' || ch == '\\') out += '\\';
      if (static_cast<unsigned char>(ch) >= 0x20) out += ch;  // no control characters
    }
    return out + "\"";
  };
  auto number = [&](double CaseResult::*field, const char* format) {
    return JsonArray(results, [=](const CaseResult& r) { return JsonNumber(r.*field, format); });
  };
  auto truth = [&](double TruthError::*field, const char* format) {
    return JsonArray(results,
                     [=](const CaseResult& r) { return JsonNumber(r.truth.*field, format); });
  };
  std::printf(
      "{\"case\": %s, \"constraints\": %s, \"strategy\": %s, \"triangles\": %s, \"markers\": %s, "
      "\"fast_ms\": %s, "
      "\"fast_p95_ms\": %s, \"direct_ms\": %s, \"ratio\": %s, \"max_dev\": %s, \"setup_s\": %s, "
      "\"factor_ms\": %s, \"peak_rss_mb\": %s, \"mean_mm\": %s, \"p95_mm\": %s, \"max_mm\": %s, "
      "\"feet_mean_mm\": %s, \"volume_change_pct\": %s}\n",
      JsonArray(results, [&](const CaseResult& r) { return quoted(r.name); }).c_str(),
      JsonArray(results, [&](const CaseResult& r) { return quoted(r.constraints); }).c_str(),
      JsonArray(results, [&](const CaseResult& r) { return quoted(r.strategy); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return std::to_string(r.triangles); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return std::to_string(r.markers); }).c_str(),
      number(&CaseResult::fast_median_ms, "%.3f").c_str(),
      number(&CaseResult::fast_p95_ms, "%.3f").c_str(),
      number(&CaseResult::direct_median_ms, "%.3f").c_str(),
      JsonArray(results,
                [](const CaseResult& r) {
                  return JsonNumber(r.direct_median_ms / r.fast_median_ms, "%.3f");
                })
          .c_str(),
      number(&CaseResult::max_deviation, "%.3e").c_str(),
      number(&CaseResult::fast_setup_s, "%.2f").c_str(),
      number(&CaseResult::factor_ms, "%.1f").c_str(),
      number(&CaseResult::peak_rss_mb, "%.1f").c_str(), truth(&TruthError::mean_mm, "%.2f").c_str(),
      truth(&TruthError::p95_mm, "%.2f").c_str(), truth(&TruthError::max_mm, "%.2f").c_str(),
      truth(&TruthError::feet_mean_mm, "%.2f").c_str(),
      truth(&TruthError::volume_change_pct, "%.3f").c_str());
}

// ------------------------------------------------------------ the picture --

// Frame `frame` of the generated performer's CMU walk, retargeted onto its
// own rest body without and with constraints, beside the truth.
void MakePicture(Inputs& inputs, int frame, const fs::path& path) {
  SessionSpec session;  // tall_slim, the CMU walk at 25 fps, with its truth
  const SimulatedTake& take = inputs.Take(session);
  const int frames = static_cast<int>(take.template_poses.size());
  if (frame >= frames || frame >= static_cast<int>(take.performer_poses.size())) {
    throw InputError("--picture-frame: " + std::to_string(frame) + " is past the " +
                     std::to_string(frames) + " frames loaded (see --frames)");
  }
  const LabelledScan own{take.performer_rest, take.performer_labels};
  const Correspondences markers =
      SuggestMarkers(take.template_reference, take.template_labels, own, 96);
  std::vector<PicturePanel> panels;
  for (const PositionConstraints mode :
       {PositionConstraints::kNone, PositionConstraints::kMarkers}) {
    RetargetOptions options;
    options.constraints = mode;
    Retargeter retargeter(take.performer_rest, take.template_reference, markers, options);
    Vertices out;
    for (int i = 0; i <= frame; ++i) retargeter.Deform(take.template_poses[i], &out);
    const double mean_mm = 1e3 * (out - take.performer_poses[frame]).rowwise().norm().mean();
    char caption[96];
    std::snprintf(caption, sizeof caption, "%s: mean error %.0f mm",
                  mode == PositionConstraints::kNone ? "paper method" : "with constraints",
                  mean_mm);
    panels.push_back({caption, out});
  }
  panels.push_back({"ground truth (white outline)", take.performer_poses[frame]});
  WritePicture(take.performer_rest, panels, path);
  std::fprintf(stderr, "picture of frame %d written to %s\n", frame, path.string().c_str());
}

// ------------------------------------------------------------- main --

struct BenchOptions {
  bool quick = false;
  int frames = -1;  // -1: 120, or 30 with --quick
  std::vector<std::string> groups = kGroups;
  std::vector<std::string> match;  // case names containing any of these
  PositionConstraints constraints = RetargetOptions().constraints;
  bool one_thread_too = false;
  bool list = false;
  bool picture_only = false;  // --picture without the cases
  fs::path cache;
  fs::path picture;
  int picture_frame = 60;
};

int Run(BenchOptions o) {
  CheckOutputLocation(o.cache, "--cache");
  if (!o.picture.empty()) CheckOutputLocation(o.picture, "--picture");
  if (o.picture_only && o.picture.empty()) throw InputError("--picture-only: give --picture FILE");
  if (o.frames < 0) o.frames = o.quick ? 30 : 120;
  for (const std::string& group : o.groups) {
    if (std::find(kGroups.begin(), kGroups.end(), group) == kGroups.end())
      throw InputError("--groups: '" + group +
                       "' is not one of tubes, sizes, markers, clips, truth");
  }
  std::vector<CaseSpec> cases;
  for (const CaseSpec& c : AllCases(o.quick, o.constraints)) {
    if (std::find(o.groups.begin(), o.groups.end(), c.group) == o.groups.end()) continue;
    const bool matched =
        o.match.empty() || std::any_of(o.match.begin(), o.match.end(), [&](const std::string& m) {
          return c.name.find(m) != std::string::npos;
        });
    if (matched) cases.push_back(c);
  }
  if (o.list) {
    for (const CaseSpec& c : cases) std::printf("%-8s %s\n", c.group.c_str(), c.name.c_str());
    return 0;
  }
  const bool needs_shared_data =
      std::any_of(cases.begin(), cases.end(),
                  [](const CaseSpec& c) { return c.group != "tubes"; }) ||
      !o.picture.empty();
  if (needs_shared_data && !fs::exists(fs::path(SCANIMATE_SHARED_DATA) / "mocap")) {
    std::fprintf(stderr, "%s missing: only the tube cases run\n", SCANIMATE_SHARED_DATA "/mocap");
    cases.erase(std::remove_if(cases.begin(), cases.end(),
                               [](const CaseSpec& c) { return c.group != "tubes"; }),
                cases.end());
    o.picture.clear();
  }
  if (o.picture_only) cases.clear();

  Inputs inputs(o.cache, o.frames);
  std::vector<CaseResult> results;
  for (const CaseSpec& spec : cases) {
    std::fprintf(stderr, "building case %s\n", spec.name.c_str());
    const BenchCase c = inputs.Build(spec);
    results.push_back(RunCase(spec, c, o.one_thread_too || spec.group == "tubes"));
    PrintTable(results.back());
  }
  if (!o.picture.empty()) MakePicture(inputs, o.picture_frame, o.picture);
  PrintJson(results);
  return 0;
}

}  // namespace
}  // namespace scanimate::retarget::bench

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  using scanimate::retarget::PositionConstraints;
  scanimate::retarget::bench::BenchOptions o;
  const char* tmp = std::getenv("TMPDIR");
  o.cache = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / "scanimate_bench_retarget";
  bool headline = false;
  CLI::App cli(
      "Retarget benchmark: the direct method against the fast one, on the studio's workload",
      "bench_retarget");
  cli.add_flag("--quick", o.quick, "Only the 20 K-triangle tube, 30 frames (the smoke test)");
  cli.add_option("--frames", o.frames, "Frames per case, at most (default 120, or 30 with --quick)")
      ->check(BoundedCount(3, 100000));
  cli.add_option("--groups", o.groups,
                 "Case groups, comma-separated: tubes, sizes, markers, clips, truth (default: all)")
      ->delimiter(',');
  cli.add_option("--match", o.match,
                 "Only the cases whose name contains this text (repeat for several; --list "
                 "shows the names)");
  cli.add_flag("--headline", headline,
               "Only the headline case: the 300 K scan, 96 markers, the CMU walk at 25 fps");
  AddChoice(&cli, "--constraints", o.constraints,
            {{"none", PositionConstraints::kNone}, {"markers", PositionConstraints::kMarkers}},
            "Position constraints of every case but the truth cases, which run both (default: "
            "the library's, markers)");
  cli.add_flag("--one-thread", o.one_thread_too,
               "Also time the fast method on one thread (always done for the tubes)");
  cli.add_flag("--list", o.list, "List the chosen cases and exit");
  cli.add_option("--cache", o.cache, "Folder of the generated sessions and scans (reused)")
      ->capture_default_str();
  cli.add_option("--picture", o.picture,
                 "Also write the docs' picture (PNG/JPEG): a frame of tall_slim's CMU walk, "
                 "paper method, constraints and ground truth side by side");
  cli.add_flag("--picture-only", o.picture_only, "Only write the picture (no cases)");
  cli.add_option("--picture-frame", o.picture_frame, "The picture's frame (at 25 fps)")
      ->check(BoundedCount(0, 100000))
      ->capture_default_str();
  return ParseAndRun(cli, argc, argv, [&] {
    if (headline) {
      o.groups = {"sizes"};
      o.match = {"short_heavy 300K, 96 markers"};
    }
    return scanimate::retarget::bench::Run(o);
  });
}
