// scanimate example: writes a generated retarget input (the embedded default
// of the demo): an articulated chain template, its motion, a target tube of
// another size and their correspondences (its options: example_options.cc).
#include <vector>

#include <spdlog/spdlog.h>

#include "command_line.h"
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

// Creates the output folder and writes the example into it.
void WriteFiles(const ExampleCommandOptions& o, const sim::ChainTemplate& chain, const Mesh& target,
                const retarget::Correspondences& correspondences,
                const std::vector<sim::ChainPose>& motion) {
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
void WriteExample(const ExampleCommandOptions& o) {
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

int RunExample(const ExampleCommandOptions& o) {
  WriteExample(o);
  return kExitOk;
}

}  // namespace scanimate::app
