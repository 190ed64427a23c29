// scripts/bench live: the live chain (live/live.h) on the demo's workload:
// a 10 s walk of a generated performer before the full 8-camera rig
// (640x480, 25 fps), the shape fitted on the first second, a generated scan
// of a tall, slim person (100 K triangles, and 300 K), the daemons as
// processes on this machine. Prints a table; the last line is
//   {"frames": N, "fps": F, "latency_median_ms": M, "latency_p95_ms": P,
//    "dropped": D, "mpjpe_mm": E, "scan_triangles": T}
// of the 100 K case, with "cases" holding every case's figures.
// The inputs are cached under $TMPDIR/scanimate_bench_live.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_cli.h"
#include "scanimate/core/error.h"
#include "scanimate/live/live.h"

namespace scanimate::bench {
namespace {

namespace fs = std::filesystem;

struct Options {
  double seconds = 10;
  std::vector<int> triangles = {100000, 300000};
  int tracker_threads = 1;
  bool preview = false;
  bool lossless = false;
};

// Appended, not `"'" + s + "'"`, which GCC 12 warns about (-Wrestrict, a
// false positive).
std::string Quote(const fs::path& path) {
  std::string quoted = "'";
  quoted.append(path.string());
  quoted.push_back('\'');
  return quoted;
}

void Run(const std::string& command) {
  std::fprintf(stderr, "bench_live: %s\n", command.c_str());
  if (std::system(command.c_str()) != 0) throw std::runtime_error("failed: " + command);
}

int RunBench(const Options& o) {
  const fs::path program =
      fs::read_symlink("/proc/self/exe").parent_path().parent_path() / "app" / "scanimate";
  if (!fs::exists(program)) throw InputError(program.string() + ": build the scanimate program");
  const fs::path cache = fs::temp_directory_path() / "scanimate_bench_live";
  char seconds[32];
  std::snprintf(seconds, sizeof(seconds), "%g", o.seconds);
  const fs::path session = cache / ("session_" + std::string(seconds) + "s");
  const fs::path tracked = cache / ("tracked_" + std::string(seconds) + "s");
  fs::create_directories(cache);
  if (!fs::exists(session / "session.yaml")) {
    fs::remove_all(session);
    Run(Quote(program) + " sim --out " + Quote(session) + " --duration " + seconds);
  }
  if (!fs::exists(tracked / "shape.json")) {
    Run(Quote(program) + " track " + Quote(session) + " --out " + Quote(tracked) +
        " --frames 25 --overwrite --quiet");
  }
  struct Case {
    int triangles;
    live::LiveReport report;
  };
  std::vector<Case> cases;
  for (const int triangles : o.triangles) {
    const fs::path scan = cache / ("scan_" + std::to_string(triangles));
    if (!fs::exists(scan / "correspondences.json")) {
      fs::remove_all(scan);
      Run(Quote(program) + " scan --out " + Quote(scan) + " --performer tall_slim --triangles " +
          std::to_string(triangles) + " --template " + Quote(tracked));
    }
    live::LiveOptions run;
    run.program = program;
    run.session = session;
    run.tracked = tracked;
    run.scan = scan / "scan.ply";
    run.correspondences = scan / "correspondences.json";
    run.out = cache / ("run_" + std::to_string(triangles));
    fs::remove_all(run.out);
    run.tracker_threads = o.tracker_threads;
    run.lossless = o.lossless;
    run.preview = o.preview;
    run.record_ply = o.preview;
    std::fprintf(stderr, "bench_live: live run, %d-triangle scan\n", triangles);
    cases.push_back({triangles, live::RunLive(run)});
  }

  std::printf("\n%-10s %7s %7s %8s %12s %9s %9s %9s %10s\n", "triangles", "frames", "scans",
              "dropped", "fps", "median_ms", "p95_ms", "mpjpe_mm", "startup_s");
  for (const Case& c : cases) {
    const live::LiveReport& r = c.report;
    std::printf("%-10d %7lld %7lld %8lld %12.1f %9.0f %9.0f %9.1f %10.1f\n", r.scan_triangles,
                static_cast<long long>(r.frames), static_cast<long long>(r.scans),
                static_cast<long long>(r.dropped), r.fps, r.latency_median_ms, r.latency_p95_ms,
                r.mpjpe_mm, r.retarget_startup_s);
  }
  auto figures = [](const live::LiveReport& r) {
    return "\"frames\": " + std::to_string(r.frames) + ", \"fps\": " + JsonNumber(r.fps, "%.2f") +
           ", \"latency_median_ms\": " + JsonNumber(r.latency_median_ms, "%.1f") +
           ", \"latency_p95_ms\": " + JsonNumber(r.latency_p95_ms, "%.1f") +
           ", \"dropped\": " + std::to_string(r.dropped) + ", \"mpjpe_mm\": " +
           (r.has_ground_truth ? JsonNumber(r.mpjpe_mm, "%.1f") : std::string("null")) +
           ", \"scan_triangles\": " + std::to_string(r.scan_triangles);
  };
  std::string line = "{" + figures(cases.front().report) + ", \"cases\": [";
  for (std::size_t i = 0; i < cases.size(); ++i)
    line += (i ? ", {" : "{") + figures(cases[i].report) + "}";
  std::printf("%s]}\n", line.c_str());
  return 0;
}

}  // namespace
}  // namespace scanimate::bench

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  Options o;
  CLI::App cli{"The live chain on the demo's workload (docs/live.md)"};
  cli.add_option("--seconds", o.seconds, "Length of the walk")
      ->check(FiniteNumber(1, 600))
      ->capture_default_str();
  cli.add_option("--triangles", o.triangles, "Scan sizes, one live run each")
      ->check(BoundedCount(1000, 2000000));
  cli.add_option("--tracker-threads", o.tracker_threads, "The tracker daemon's threads")
      ->check(BoundedCount(1, 256))
      ->capture_default_str();
  cli.add_flag("--preview", o.preview, "Also record PLY frames and write the preview");
  cli.add_flag("--lossless", o.lossless,
               "Every frame set tracked and deformed, in order (scanimate live --lossless)");
  return ParseAndRun(cli, argc, argv, [&] { return RunBench(o); });
}
