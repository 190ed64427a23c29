// scanimate scan: writes a generated (or MakeHuman) body scan, the target of
// retargeting, and optionally suggested correspondences from a simulated
// session's template onto it. Its options: scan_options.cc. Parts of a scan
// that are not body (a pedestal, a loose fragment) are kept at rest
// ("fixed_components", docs/correspondences.md), each said on stderr.
#include <optional>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "performer_options.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/session.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::app {
using tracking::ReadTemplateLabels;
using tracking::TemplateMarkerTriangles;

// Validate first, create last: the output location, the session and its
// ground truth are checked, and the correspondences suggested and validated,
// before scan.ply is written.
int RunScan(const ScanCommandOptions& o) {
  CheckOutputLocation(o.output_folder, "--out");
  std::optional<SessionReader> session;
  Mesh reference;
  std::vector<int> labels;
  std::filesystem::path reference_file, labels_file;
  if (!o.template_session.empty()) {
    // The template in its performer's rest pose, with its segment labels:
    // a session's ground truth, or what `scanimate track` wrote (the same
    // two files at the top of its output folder).
    if (std::filesystem::exists(o.template_session / "session.yaml")) {
      session.emplace(o.template_session);
      reference_file = session->GroundTruthPath("template_reference.obj");
      labels_file = session->GroundTruthPath("template_labels.json");
    } else {
      reference_file = o.template_session / "template_reference.obj";
      labels_file = o.template_session / "template_labels.json";
      if (!std::filesystem::exists(reference_file)) {
        throw InputError("--template: '" + o.template_session.string() +
                         "' is neither a session (no session.yaml) nor the output of "
                         "scanimate track (no template_reference.obj)");
      }
    }
    reference = ReadMesh(reference_file);
    labels = ReadTemplateLabels(labels_file);
  }
  const sim::Person scan = MakePerformer(o.performer);
  const std::filesystem::path scan_file = o.output_folder / "scan.ply";
  const std::filesystem::path correspondences_file = o.output_folder / "correspondences.json";
  std::optional<retarget::Correspondences> correspondences;
  if (!reference_file.empty()) {
    const std::vector<int> scan_labels = sim::TriangleBones(scan);
    // Size checked by SuggestScanCorrespondences before the markers are
    // picked from the labels.
    const std::vector<int> markers = labels.size() == static_cast<std::size_t>(reference.F.rows())
                                         ? TemplateMarkerTriangles(labels, o.markers_per_segment)
                                         : std::vector<int>{};
    std::vector<std::string> notes;
    correspondences = retarget::SuggestScanCorrespondences(
        {&reference, &labels, reference_file.string(), labels_file.string()},
        {&scan.rest_mesh, &scan_labels, scan_file.string(), "the scan's bone labels"}, markers,
        correspondences_file.string(), &notes);
    for (const auto& note : notes) spdlog::info("scan: {}", note);
  }

  std::filesystem::create_directories(o.output_folder);
  WriteMesh(scan_file, scan.rest_mesh, MeshFormat::kPlyBinary);
  spdlog::info("scan: '{}', {:.2f} m, {} triangles, written to {}", scan.name, scan.shape.Height(),
               scan.rest_mesh.F.rows(), scan_file.string());
  if (!correspondences) return kExitOk;
  retarget::WriteCorrespondences(correspondences_file, *correspondences);
  spdlog::info(
      "scan: {} correspondences from the template of {}{} written to {}",
      correspondences->pairs.size(), o.template_session.string(),
      correspondences->fixed_components.empty()
          ? ""
          : ", " + std::to_string(correspondences->fixed_components.size()) + " fixed component(s)",
      correspondences_file.string());
  return kExitOk;
}

}  // namespace scanimate::app
