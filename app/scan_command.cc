// scanimate scan: writes a generated (or MakeHuman) body scan, the target of
// retargeting, and optionally suggested correspondences from a simulated
// session's template onto it.
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "performer_options.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/session.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::app {
using tracking::ReadTemplateLabels;
using tracking::TemplateMarkerTriangles;

namespace {

struct ScanCommandOptions {
  std::filesystem::path output_folder;
  PerformerChoice performer;
  std::filesystem::path template_session;
  int markers_per_segment = 6;
};

int RunScan(const ScanCommandOptions& o) {
  if (o.markers_per_segment < 1 || o.markers_per_segment > 200) {
    throw InputError("--markers-per-segment must be in 1..200");
  }
  // Open the template's session first: bad input fails before anything is written.
  std::optional<SessionReader> session;
  if (!o.template_session.empty()) session.emplace(o.template_session);
  const sim::Person scan = MakePerformer(o.performer);
  std::filesystem::create_directories(o.output_folder);
  const std::filesystem::path scan_file = o.output_folder / "scan.ply";
  WriteMesh(scan_file, scan.rest_mesh, MeshFormat::kPlyBinary);
  spdlog::info("scan: '{}', {:.2f} m, {} triangles, written to {}", scan.name, scan.shape.Height(),
               scan.rest_mesh.F.rows(), scan_file.string());
  if (!session) return kExitOk;

  // The session's ground-truth template, in its performer's rest pose, with
  // its segment labels: pair marker triangles with scan triangles of the
  // same bone.
  const std::filesystem::path reference_file = session->GroundTruthPath("template_reference.obj");
  const Mesh reference = ReadMesh(reference_file);
  const std::vector<int> labels =
      ReadTemplateLabels(session->GroundTruthPath("template_labels.json"));
  if (labels.size() != static_cast<std::size_t>(reference.F.rows())) {
    throw InputError(session->GroundTruthPath("template_labels.json").string() + ": " +
                     std::to_string(labels.size()) + " labels for the " +
                     std::to_string(reference.F.rows()) + " triangles of " +
                     reference_file.string());
  }
  const std::vector<int> markers = TemplateMarkerTriangles(labels, o.markers_per_segment);
  Correspondences correspondences = NearestTriangleCorrespondences(
      reference, scan.rest_mesh, markers, labels, sim::TriangleBones(scan));
  const std::filesystem::path correspondences_file = o.output_folder / "correspondences.json";
  correspondences.source = correspondences_file.string();
  ValidateCorrespondences(correspondences, reference, scan.rest_mesh,
                          correspondences_file.string());
  WriteCorrespondences(correspondences_file, correspondences);
  spdlog::info("scan: {} correspondences from the template of {} written to {}",
               correspondences.pairs.size(), o.template_session.string(),
               correspondences_file.string());
  return kExitOk;
}

}  // namespace

CommandRunner AddScanCommand(CLI::App& app) {
  auto o = std::make_shared<ScanCommandOptions>();
  // A scan is someone else than the default performer, at scan resolution.
  o->performer.performer = "tall_slim";
  o->performer.triangles = 100000;
  CLI::App* sub = app.add_subcommand(
      "scan", "Write a generated body scan (and correspondences from a session's template)");
  sub->add_option("--out", o->output_folder, "Output folder: scan.ply (and correspondences.json)")
      ->required();
  AddPerformerOptions(sub, &o->performer);
  sub->add_option("--template", o->template_session,
                  "A simulated session: suggest correspondences from its template onto the scan");
  sub->add_option("--markers-per-segment", o->markers_per_segment,
                  "Marker triangles per template segment")
      ->capture_default_str();
  return [o]() { return RunScan(*o); };
}

}  // namespace scanimate::app
