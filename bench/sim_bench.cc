// Simulated-studio benchmark: frame sets of the default 8-camera rig (colour
// + ground-truth silhouette of every view, read back to the CPU) of a
// generated ~50 K-triangle performer walking, with faults off. Side by side:
// skinning alone, whole frame sets, and frame sets written as a session (PNG
// encoding included). Prints figures and, as the last line, one JSON object.
// Never fails on time.
//
//   bench_sim [--quick] [--frames N] [--width W --height H] [--cameras N]
//             [--triangles N] [--bayer]
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "bench_cli.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/studio.h"

namespace scanimate::sim {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct BenchOptions {
  int frames = 100;
  int written_frames = 20;
  SimulationOptions simulation;
  PersonOptions person;
};

int Run(BenchOptions o) {
  SimulationOptions& options = o.simulation;
  PersonOptions& person_options = o.person;
  const int frames = o.frames, written_frames = o.written_frames;
  std::string why;
  if (!options.IsValid(&why) || !person_options.IsValid(&why)) throw InputError(why);

  auto start = Clock::now();
  Person performer = GeneratePerson(person_options);
  const double person_s = SecondsSince(start);
  const long long triangles = performer.rest_mesh.F.rows();
  WalkOptions walk;
  walk.shape = performer.shape;
  const tracking::MotionClip motion = GenerateWalk(walk);
  std::printf("performer: %lld triangles, generated in %.2f s; walk of %d frames\n", triangles,
              person_s, motion.NumFrames());

  start = Clock::now();
  for (int k = 0; k < frames; ++k) PosePerson(performer, motion.poses[k % motion.poses.size()]);
  const double skinning_ms = 1e3 * SecondsSince(start) / frames;

  StudioSimulation simulation(performer, motion, options);
  std::printf("renderer: %s\n", simulation.RendererDescription().c_str());
  SimulatedFrameSet set;
  for (int k = 0; k < 3; ++k) simulation.RenderFrameSet(k, &set);  // warm up: shaders, buffers
  start = Clock::now();
  for (int k = 0; k < frames; ++k) simulation.RenderFrameSet(k % simulation.num_frames(), &set);
  const double frame_set_s = SecondsSince(start) / frames;
  const double fps = 1.0 / frame_set_s;

  options.num_frames = written_frames;
  StudioSimulation writing(performer, motion, options);
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / ("scanimate_bench_sim_" + std::to_string(getpid()));
  std::filesystem::remove_all(folder);
  const SimulationSummary summary = WriteSimulatedSession(writing, folder);
  std::filesystem::remove_all(folder);

  std::printf("%d views of %dx%d, %lld triangles, %d frame sets\n", options.rig.num_cameras,
              options.rig.width, options.rig.height, triangles, frames);
  std::printf("  skinning alone         %8.2f ms per frame\n", skinning_ms);
  std::printf("  frame set (all views)  %8.2f ms  -> %.1f frame sets/s, %.0f views/s\n",
              1e3 * frame_set_s, fps, fps * options.rig.num_cameras);
  std::printf(
      "  written as a session   %8.2f ms  -> %.1f frame sets/s (PNG level 1, %.1f MB per frame "
      "set)\n",
      1e3 * summary.seconds / summary.frame_sets, summary.frame_sets / summary.seconds,
      summary.bytes / 1e6 / summary.frame_sets);
  std::printf(
      "{\"views\": %d, \"width\": %d, \"height\": %d, \"triangles\": %lld, \"fps\": %.1f}\n",
      options.rig.num_cameras, options.rig.width, options.rig.height, triangles, fps);
  return 0;
}

}  // namespace
}  // namespace scanimate::sim

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::sim::BenchOptions o;
  o.person.target_triangles = 50000;
  bool quick = false;
  scanimate::sim::RigOptions& rig = o.simulation.rig;
  CLI::App cli("Simulated-studio benchmark: frame sets of the default rig", "bench_sim");
  cli.add_flag("--quick", quick, "10 frame sets, 3 written (the smoke test)");
  cli.add_option("--frames", o.frames, "Frame sets to time")->check(BoundedCount(1, 100000));
  cli.add_option("--width", rig.width, "Image width")->check(BoundedCount(16, 1920));
  cli.add_option("--height", rig.height, "Image height")->check(BoundedCount(16, 1200));
  cli.add_option("--cameras", rig.num_cameras, "Cameras")->check(BoundedCount(1, 64));
  cli.add_option("--triangles", o.person.target_triangles, "Performer triangles")
      ->check(BoundedCount(20000, 500000));
  cli.add_flag("--bayer", o.simulation.studio.bayer, "Raw BGGR Bayer frames");
  return ParseAndRun(cli, argc, argv, [&] {
    if (quick) {
      o.frames = 10;
      o.written_frames = 3;
    }
    return scanimate::sim::Run(o);
  });
}
