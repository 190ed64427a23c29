// Retarget benchmark: the direct (paper) method against the fast one on
// generated tubes and, where ../shared/data is present, MakeHuman bodies at
// scan resolution. Prints a table per case and, as the last line on standard
// output, one JSON object with the figures. Never fails on time.
//
//   bench_retarget [--quick] [--frames N]      (--help for the options)
//
// --quick: only the 20 K-triangle tube, 30 frames (the smoke test).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::retarget {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct BenchCase {
  std::string name;
  Mesh target;
  Mesh template_reference;
  Correspondences correspondences;
  std::vector<Vertices> posed_template;  // one per frame, in order
};

struct CaseResult {
  std::string name;
  int triangles = 0;
  int vertices = 0;
  int markers = 0;
  double fast_median_ms = 0, fast_p95_ms = 0;
  double direct_median_ms = 0, direct_p95_ms = 0;
  double max_deviation = 0;  // max over frames and vertices, / target bbox diagonal
  double factor_ms = 0;      // fast retargeter's analysis + factorisation
  double direct_setup_ms = 0, fast_setup_ms = 0;
  std::string ordering;
  std::string orderings_tried;
  double factor_nonzeros = 0;
  double float_solve_error = 0;
  bool harmonic_basis = false;
  // Medians per phase (RetargetFrameTimings) and the fast method's mean
  // Poisson solves per frame.
  RetargetFrameTimings fast_phases, direct_phases;
  double fast_solves_per_frame = 0;
  double fast_one_thread_median_ms = 0;  // what the second core gives
};

// Median of each phase over the timed frames.
RetargetFrameTimings MedianPhases(const std::vector<RetargetFrameTimings>& frames) {
  auto median = [&](double RetargetFrameTimings::*field) {
    std::vector<double> values;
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

// Nearest-rank percentile of unsorted samples (p in [0, 1]).
double Percentile(std::vector<double> samples, double p) {
  if (samples.empty()) return 0;
  std::sort(samples.begin(), samples.end());
  const double rank = p * static_cast<double>(samples.size() - 1);
  const std::size_t low = static_cast<std::size_t>(rank);
  const std::size_t high = std::min(low + 1, samples.size() - 1);
  return samples[low] + (rank - static_cast<double>(low)) * (samples[high] - samples[low]);
}

Eigen::Vector3d Centroid(const Mesh& mesh, Eigen::Index f) {
  return (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2)))
             .transpose() /
         3.0;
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
  c.name = "tube " + std::to_string(c.target.F.rows() / 1000) + "K";

  c.correspondences = NearestTriangleCorrespondences(c.template_reference, c.target,
                                                     sim::ChainMarkerTriangles(chain, 8));

  const std::vector<sim::ChainPose> motion =
      sim::GenerateChainMotion(segments, frames, /*fps=*/30, /*max_angle_rad=*/0.5, /*seed=*/1);
  c.posed_template.reserve(frames);
  for (const sim::ChainPose& pose : motion) c.posed_template.push_back(sim::PoseChain(chain, pose));
  return c;
}

// `count` template triangles spread over the surface: farthest-point
// sampling of centroids, starting from the topmost.
std::vector<int> FarthestPointTriangles(const Mesh& mesh, int count) {
  const Eigen::Index num_faces = mesh.F.rows();
  std::vector<Eigen::Vector3d> centroids(num_faces);
  Eigen::Index first = 0;
  for (Eigen::Index f = 0; f < num_faces; ++f) {
    centroids[f] = Centroid(mesh, f);
    if (centroids[f].y() > centroids[first].y()) first = f;
  }
  std::vector<double> distance(num_faces, std::numeric_limits<double>::infinity());
  std::vector<int> chosen;
  Eigen::Index next = first;
  while (static_cast<int>(chosen.size()) < std::min<Eigen::Index>(count, num_faces)) {
    chosen.push_back(static_cast<int>(next));
    Eigen::Index farthest = 0;
    for (Eigen::Index f = 0; f < num_faces; ++f) {
      distance[f] = std::min(distance[f], (centroids[f] - centroids[next]).squaredNorm());
      if (distance[f] > distance[farthest]) farthest = f;
    }
    next = farthest;
  }
  return chosen;
}

// Real-body case: the MakeHuman base mesh, warped, drives its own Loop
// subdivision (a scan-resolution target of the same shape).
BenchCase MakeBodyCase(const Mesh& template_body, const Mesh& target_body,
                       const std::vector<Vertices>& posed) {
  BenchCase c;
  c.template_reference = template_body;
  c.target = target_body;
  c.name = "MakeHuman " + std::to_string(c.target.F.rows() / 1000) + "K";
  c.correspondences = NearestTriangleCorrespondences(c.template_reference, c.target,
                                                     FarthestPointTriangles(template_body, 48));
  c.posed_template = posed;
  return c;
}

CaseResult RunCase(const BenchCase& c) {
  CaseResult result;
  result.name = c.name;
  result.triangles = static_cast<int>(c.target.F.rows());
  result.vertices = static_cast<int>(c.target.V.rows());
  result.markers = static_cast<int>(c.correspondences.pairs.size());
  std::fprintf(stderr, "[%s] %d target vertices, %d triangles, %d markers, %zu frames\n",
               c.name.c_str(), result.vertices, result.triangles, result.markers,
               c.posed_template.size());

  RetargetOptions direct_options;
  direct_options.method = RetargetMethod::kDirect;
  RetargetOptions fast_options;
  fast_options.method = RetargetMethod::kFast;

  Clock::time_point start = Clock::now();
  Retargeter direct(c.target, c.template_reference, c.correspondences, direct_options);
  result.direct_setup_ms = 1e3 * SecondsSince(start);
  std::fprintf(stderr, "[%s] direct set up in %.0f ms\n", c.name.c_str(), result.direct_setup_ms);
  start = Clock::now();
  Retargeter fast(c.target, c.template_reference, c.correspondences, fast_options);
  result.fast_setup_ms = 1e3 * SecondsSince(start);
  std::fprintf(stderr, "[%s] fast set up in %.0f ms\n", c.name.c_str(), result.fast_setup_ms);

  const RetargetSetupSummary& summary = fast.setup_summary();
  result.factor_ms = 1e3 * summary.factor_seconds;
  result.ordering = summary.ordering;
  result.factor_nonzeros = summary.factor_nonzeros;
  result.orderings_tried = summary.orderings_tried;
  result.float_solve_error = summary.float_solve_error;
  result.harmonic_basis = summary.harmonic_basis;

  // Frames in order through both (sign consistency and the fast method's
  // warm start depend on it); the first two are warm-up, untimed.
  const double diagonal = BoundingBoxDiagonal(c.target.V);
  const int warm_up = 2;
  std::vector<double> direct_ms, fast_ms;
  std::vector<RetargetFrameTimings> direct_phases, fast_phases;
  int fast_solves = 0;
  Vertices direct_out, fast_out;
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
    if ((i + 1) % 20 == 0 || i + 1 == frames) {
      std::fprintf(stderr, "[%s] frame %d/%d: direct %.1f ms, fast %.1f ms, deviation %.2e\n",
                   c.name.c_str(), i + 1, frames, direct_frame_ms, fast_frame_ms, deviation);
    }
  }
  result.fast_median_ms = Percentile(fast_ms, 0.5);
  result.fast_p95_ms = Percentile(fast_ms, 0.95);
  result.direct_median_ms = Percentile(direct_ms, 0.5);
  result.direct_p95_ms = Percentile(direct_ms, 0.95);
  result.direct_phases = MedianPhases(direct_phases);
  result.fast_phases = MedianPhases(fast_phases);
  result.fast_solves_per_frame =
      fast_ms.empty() ? 0 : static_cast<double>(fast_solves) / static_cast<double>(fast_ms.size());

  // The fast method on one core, same frames: what the parallel parts give.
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
  return result;
}

void PrintTable(const CaseResult& r) {
  const double ratio = r.fast_median_ms > 0 ? r.direct_median_ms / r.fast_median_ms : 0;
  std::printf("== %s ==\n", r.name.c_str());
  std::printf("  target           %d triangles, %d vertices, %d markers\n", r.triangles, r.vertices,
              r.markers);
  std::printf("  fast   per frame median %8.2f ms   p95 %8.2f ms\n", r.fast_median_ms,
              r.fast_p95_ms);
  std::printf("  direct per frame median %8.2f ms   p95 %8.2f ms\n", r.direct_median_ms,
              r.direct_p95_ms);
  std::printf("  ratio (direct / fast median)  %.2f\n", ratio);
  std::printf("  max deviation fast vs direct  %.3e of the bbox diagonal\n", r.max_deviation);
  std::printf("  factor           %.1f ms, %s chosen (tried: %s)\n", r.factor_ms,
              r.ordering.c_str(), r.orderings_tried.c_str());
  std::printf("  set up           direct %.1f ms, fast %.1f ms\n", r.direct_setup_ms,
              r.fast_setup_ms);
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
  std::printf("  fast, one thread median %8.2f ms (parallel speed-up %.2f)\n",
              r.fast_one_thread_median_ms,
              r.fast_median_ms > 0 ? r.fast_one_thread_median_ms / r.fast_median_ms : 0.0);
  std::fflush(stdout);
}

std::string JsonList(const std::vector<CaseResult>& results, double (*field)(const CaseResult&),
                     const char* format) {
  std::string out = "[";
  char buffer[64];
  for (std::size_t i = 0; i < results.size(); ++i) {
    const double value = field(results[i]);
    if (i > 0) out += ", ";
    if (std::isfinite(value)) {
      std::snprintf(buffer, sizeof(buffer), format, value);
      out += buffer;
    } else {
      out += "null";  // JSON has no NaN or infinity
    }
  }
  return out + "]";
}

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

// Parses the command line like the app (CLI11): 0 for --help, 2 for bad
// arguments with CLI11's one-line reason, -1 to go on.
int ParseArguments(int argc, char** argv, bool* quick, int* frames) {
  CLI::App app("Retarget benchmark: the direct method against the fast one", "bench_retarget");
  app.add_flag("--quick", *quick, "Only the 20 K-triangle tube, 30 frames (the smoke test)");
  app.add_option("--frames", *frames, "Frames per case (default 120, or 30 with --quick)")
      ->check(CLI::Range(3, 100000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "bench_retarget: %s\n", e.what());
    return 2;
  }
  return -1;
}

int Main(int argc, char** argv) {
  bool quick = false;
  int frames = -1;  // -1: 120, or 30 with --quick
  if (const int exit_code = ParseArguments(argc, argv, &quick, &frames); exit_code >= 0)
    return exit_code;

  if (frames < 0) frames = quick ? 30 : 120;

  std::vector<CaseResult> results;
  const std::vector<int> tube_sizes =
      quick ? std::vector<int>{20000} : std::vector<int>{20000, 80000, 330000};
  for (const int size : tube_sizes) {
    std::fprintf(stderr, "building tube case, about %d triangles\n", size);
    results.push_back(RunCase(MakeTubeCase(size, frames)));
    PrintTable(results.back());
  }

  const std::filesystem::path base_obj = SCANIMATE_SHARED_DATA "/makehuman/3dobjs/base.obj";
  if (quick) {
    std::fprintf(stderr, "--quick: MakeHuman cases skipped\n");
  } else if (!std::filesystem::exists(base_obj)) {
    std::fprintf(stderr, "%s missing: MakeHuman cases skipped\n", base_obj.c_str());
  } else {
    std::fprintf(stderr, "loading %s\n", base_obj.c_str());
    const Mesh template_body = sim::LoadMakeHumanBody(base_obj, 0);
    std::vector<Vertices> posed;
    posed.reserve(frames);
    for (int i = 0; i < frames; ++i) {
      posed.push_back(sim::SmoothWarp(template_body.V, static_cast<double>(i) / (frames - 1)));
    }
    // LoadMakeHumanBody(base_obj, levels) is the level-0 body Loop-subdivided
    // `levels` times: subdivide once per level instead of reloading.
    Mesh target = template_body;
    for (int level = 1; level <= 2; ++level) {
      target = sim::LoopSubdivide(target, 1);
      results.push_back(RunCase(MakeBodyCase(template_body, target, posed)));
      PrintTable(results.back());
    }
  }

  std::printf(
      "{\"triangles\": %s, \"fast_ms\": %s, \"direct_ms\": %s, \"ratio\": %s, "
      "\"max_dev\": %s, \"factor_ms\": %s, \"peak_rss_mb\": %.1f}\n",
      JsonList(
          results, [](const CaseResult& r) { return static_cast<double>(r.triangles); }, "%.0f")
          .c_str(),
      JsonList(
          results, [](const CaseResult& r) { return r.fast_median_ms; }, "%.3f")
          .c_str(),
      JsonList(
          results, [](const CaseResult& r) { return r.direct_median_ms; }, "%.3f")
          .c_str(),
      JsonList(
          results,
          [](const CaseResult& r) {
            return r.fast_median_ms > 0 ? r.direct_median_ms / r.fast_median_ms : 0.0;
          },
          "%.3f")
          .c_str(),
      JsonList(
          results, [](const CaseResult& r) { return r.max_deviation; }, "%.3e")
          .c_str(),
      JsonList(
          results, [](const CaseResult& r) { return r.factor_ms; }, "%.1f")
          .c_str(),
      PeakRssMb());
  return 0;
}

}  // namespace
}  // namespace scanimate::retarget

// Exit codes as the app's: 0 done, 2 bad input, 1 unexpected failure.
int main(int argc, char** argv) {
  try {
    return scanimate::retarget::Main(argc, argv);
  } catch (const scanimate::InputError& e) {
    std::fprintf(stderr, "bench_retarget: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_retarget: unexpected error: %s\n", e.what());
    return 1;
  }
}
