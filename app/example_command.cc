// scanimate example: writes a generated retarget input (the embedded default
// of the demo): an articulated chain template, its motion, a target tube of
// another size and their correspondences.
#include <memory>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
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

void WriteExample(const ExampleOptions& o) {
  if (o.segments < 2 || o.segments > 64) throw InputError("--segments must be in 2..64");
  if (o.frames < 1) throw InputError("--frames must be at least 1");
  if (o.target_triangles < 500) throw InputError("--target-triangles must be at least 500");
  std::filesystem::create_directories(o.output_folder);
  const double segment_length = 0.3;
  const auto chain = sim::MakeChainTemplate(o.segments, segment_length, 0.05, 6, 12);
  const Mesh target =
      sim::MakeTubeWithTriangles(0.08, 1.15 * segment_length * o.segments, o.target_triangles);
  const auto correspondences = retarget::NearestTriangleCorrespondences(
      chain.mesh, target, sim::ChainMarkerTriangles(chain, o.markers_per_segment));
  WriteMesh(o.output_folder / "template_reference.obj", chain.mesh, MeshFormat::kObj);
  WriteMesh(o.output_folder / "target.ply", target, MeshFormat::kPlyBinary);
  retarget::WriteCorrespondences(o.output_folder / "correspondences.json", correspondences);
  Pc2Writer poses(o.output_folder / "template_poses.pc2", static_cast<int>(chain.mesh.V.rows()), 0,
                  1);
  for (const auto& pose : sim::GenerateChainMotion(o.segments, o.frames, 25.0, 0.6, o.seed))
    poses.Append(sim::PoseChain(chain, pose));
  poses.Finish();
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
  sub->add_option("--segments", options->segments, "Template segments")->capture_default_str();
  sub->add_option("--frames", options->frames, "Frames of motion (25 fps)")->capture_default_str();
  sub->add_option("--target-triangles", options->target_triangles, "Target size")
      ->capture_default_str();
  sub->add_option("--seed", options->seed, "Motion seed")->capture_default_str();
  return [options]() {
    WriteExample(*options);
    return kExitOk;
  };
}

}  // namespace scanimate::app
