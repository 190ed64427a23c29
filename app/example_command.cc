// scanimate example: writes a generated retarget input (the embedded default
// of the demo): an articulated chain template, its motion, a target tube of
// another size and their correspondences.
#include <memory>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_checks.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/pc2.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::app {
namespace {

struct ExampleOptions {
  std::filesystem::path output_folder;
  int segments = 6;
  int frames = 250;  // 10 s at 25 fps
  int target_triangles = 50000;
  int markers_per_segment = 8;
  unsigned seed = 1;
};

// Creates the output folder and writes the example into it.
void WriteFiles(const ExampleOptions& o, const sim::ChainTemplate& chain, const Mesh& target,
                const retarget::Correspondences& correspondences, const std::vector<sim::ChainPose>& motion) {
  std::filesystem::create_directories(o.output_folder);
  WriteMesh(o.output_folder / "template_reference.obj", chain.mesh, MeshFormat::kObj);
  WriteMesh(o.output_folder / "target.ply", target, MeshFormat::kPlyBinary);
  retarget::WriteCorrespondences(o.output_folder / "correspondences.json", correspondences);
  Pc2Writer pc2(o.output_folder / "template_poses.pc2", static_cast<int>(chain.mesh.V.rows()), 0,
                1);
  for (const sim::ChainPose& pose : motion) pc2.Append(sim::PoseChain(chain, pose));
  pc2.Finish();
}

// Validate first, create last: the counts are bounded by the command line,
// the output location is checked before any work, the folder is created only
// once everything is computed, and removed again when writing fails.
void WriteExample(const ExampleOptions& o) {
  CheckOutputLocation(o.output_folder, "--out");
  const double segment_length = 0.3;
  const auto chain = sim::MakeChainTemplate(o.segments, segment_length, 0.05, 6, 12);
  const Mesh target =
      sim::MakeTubeWithTriangles(0.08, 1.15 * segment_length * o.segments, o.target_triangles);
  const auto correspondences = retarget::NearestTriangleCorrespondences(
      chain.mesh, target, sim::ChainMarkerTriangles(chain, o.markers_per_segment));
  const std::vector<sim::ChainPose> motion =
      sim::GenerateChainMotion(o.segments, o.frames, 25.0, 0.6, o.seed);
  const bool existed = std::filesystem::exists(o.output_folder);
  try {
    WriteFiles(o, chain, target, correspondences, motion);
  } catch (...) {
    std::error_code ignored;
    if (!existed) std::filesystem::remove_all(o.output_folder, ignored);
    throw;
  }
  spdlog::info(
      "example: template {} triangles in {} segments, {} frames; target {} triangles; "
      "{} markers; written to {}",
      chain.mesh.F.rows(), o.segments, o.frames, target.F.rows(), correspondences.pairs.size(),
      o.output_folder.string());
}

}  // namespace

CommandRunner AddExampleCommand(CLI::App& app) {
  auto options = std::make_shared<ExampleOptions>();
  CLI::App* sub = app.add_subcommand(
      "example", "Write a generated retarget input: chain template, its motion, a target tube");
  sub->add_option("--out", options->output_folder, "Output folder")->required();
  sub->add_option("--segments", options->segments, "Template segments (2..64)")
      ->check(BoundedCount(2, 64))
      ->capture_default_str();
  sub->add_option("--frames", options->frames, "Frames of motion (25 fps, 1..100000)")
      ->check(BoundedCount(1, 100000))
      ->capture_default_str();
  sub->add_option("--target-triangles", options->target_triangles, "Target size (500..2000000)")
      ->check(BoundedCount(500, 2000000))
      ->capture_default_str();
  sub->add_option("--seed", options->seed, "Motion seed")
      ->check(BoundedCount(0, 4294967295LL))
      ->capture_default_str();
  return [options]() {
    WriteExample(*options);
    return kExitOk;
  };
}

}  // namespace scanimate::app
