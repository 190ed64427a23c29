// Studio renderer benchmark: every view of the default 8-camera rig (colour +
// silhouette, read back to the CPU) of a ~50 K-triangle stand-in performer (a
// standing tube, deformed every frame by SmoothWarp) over the studio.
// Prints figures and, as the last line on standard output, one JSON object.
// Never fails on time.
//
//   bench_render [--quick] [--frames N] [--width W --height H] [--triangles N]
//                [--bayer] [--images DIR]
//
// --quick: 10 frames (the smoke test). --images DIR: writes the first
// frame's views as PNG files. Exits 77 (skipped) without headless OpenGL.
// Besides wall time it prints the process CPU time per frame set, which the
// other load on a shared machine does not inflate.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bench_cli.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/mesh.h"
#include "scanimate/core/output_location.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/rig.h"
#include "scanimate/sim/shapes.h"

namespace scanimate {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct BenchOptions {
  int frames = 50;
  int width = 640;
  int height = 480;
  int triangles = 50000;
  bool bayer = false;
  std::string images_folder;  // empty: none written
};

int Run(const BenchOptions& o) {
  const int frames = o.frames, width = o.width, height = o.height, triangles = o.triangles;
  const bool bayer = o.bayer;
  const std::string& images_folder = o.images_folder;
  if (!images_folder.empty()) CheckOutputLocation(images_folder, "--images");
  std::string why;
  if (!sim::HeadlessOpenGlAvailable(&why)) {
    std::fprintf(stderr, "bench_render: skipped: %s\n", why.c_str());
    return 77;
  }
  sim::RigOptions rig_options;
  rig_options.width = width;
  rig_options.height = height;
  const Calibration rig = sim::MakeRig(rig_options);
  sim::StudioOptions studio;
  studio.bayer = bayer;

  // A standing tube: axis along +y from the floor, rotated +90 degrees about z.
  Mesh performer = sim::MakeTubeWithTriangles(0.22, 1.75, triangles);
  for (Eigen::Index v = 0; v < performer.V.rows(); ++v) {
    const double x = performer.V(v, 0), y = performer.V(v, 1);
    performer.V(v, 0) = -y;
    performer.V(v, 1) = x;
  }
  constexpr int kPoses = 25;
  std::vector<Vertices> poses;
  for (int p = 0; p < kPoses; ++p)
    poses.push_back(sim::SmoothWarp(performer.V, p / (kPoses - 1.0)));

  const auto setup_start = Clock::now();
  sim::StudioRenderer renderer(rig, studio);
  renderer.SetPerformer(performer.F, performer.V);
  const double setup_s = SecondsSince(setup_start);

  std::vector<sim::CameraImages> images;
  for (int warm = 0; warm < 3; ++warm) renderer.Render(poses[warm], {1.0, 0}, &images);
  if (!images_folder.empty()) {
    std::filesystem::create_directories(images_folder);
    for (std::size_t c = 0; c < images.size(); ++c) {
      const std::string base = images_folder + "/" + rig.cameras[c].name;
      WriteImageFile(base + "_colour.png", images[c].colour);
      WriteImageFile(base + "_silhouette.png", images[c].silhouette);
    }
  }
  std::vector<double> frame_ms;
  const auto start = Clock::now();
  const std::clock_t cpu_start = std::clock();
  for (int f = 0; f < frames; ++f) {
    const auto frame_start = Clock::now();
    sim::FrameConditions conditions;
    conditions.noise_seed = static_cast<uint32_t>(f);
    conditions.light_gain = 1.0 + 0.05 * ((f % 7) - 3) / 3.0;
    renderer.Render(poses[f % kPoses], conditions, &images);
    frame_ms.push_back(1e3 * SecondsSince(frame_start));
  }
  const double total_s = SecondsSince(start);
  const double cpu_s = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  std::sort(frame_ms.begin(), frame_ms.end());
  const double fps = frames / total_s;
  std::printf("device:            %s\n", renderer.DeviceDescription().c_str());
  std::printf("views:             %zu x %dx%d, bayer %s\n", rig.cameras.size(), width, height,
              bayer ? "on" : "off");
  std::printf("performer:         %ld triangles, %ld vertices\n",
              static_cast<long>(performer.F.rows()), static_cast<long>(performer.V.rows()));
  std::printf("set-up:            %.0f ms\n", 1e3 * setup_s);
  std::printf("frame sets:        %d in %.2f s\n", frames, total_s);
  std::printf("frame set time:    median %.1f ms, p95 %.1f ms\n", frame_ms[frame_ms.size() / 2],
              frame_ms[std::min(frame_ms.size() - 1, frame_ms.size() * 95 / 100)]);
  std::printf(
      "CPU per frame set:  %.1f ms (all threads; the machine's other load shows in the wall "
      "time)\n",
      1e3 * cpu_s / frames);
  std::printf("frame sets/s:      %.1f  (views/s %.0f)\n", fps, fps * rig.cameras.size());
  std::printf(
      "{\"views\": %zu, \"width\": %d, \"height\": %d, \"triangles\": %ld, \"fps\": %.2f}\n",
      rig.cameras.size(), width, height, static_cast<long>(performer.F.rows()), fps);
  return 0;
}

}  // namespace
}  // namespace scanimate

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::BenchOptions o;
  bool quick = false;
  CLI::App cli("Studio renderer benchmark: every view of the default rig", "bench_render");
  cli.add_flag("--quick", quick, "10 frame sets (the smoke test)");
  cli.add_option("--frames", o.frames, "Frame sets to time")->check(BoundedCount(1, 100000));
  cli.add_option("--width", o.width, "Image width")->check(BoundedCount(16, 1920));
  cli.add_option("--height", o.height, "Image height")->check(BoundedCount(16, 1200));
  cli.add_option("--triangles", o.triangles, "Stand-in performer's triangles")
      ->check(BoundedCount(100, 2000000));
  cli.add_flag("--bayer", o.bayer, "Raw BGGR Bayer frames");
  cli.add_option("--images", o.images_folder, "Write the first frame's views as PNG files here");
  return ParseAndRun(cli, argc, argv, [&] {
    if (quick) o.frames = 10;
    return scanimate::Run(o);
  });
}
