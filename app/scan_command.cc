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
#include "scanimate/correspond/template_files.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::app {
using tracking::TemplateMarkerTriangles;

// Validate first, create last: the output location, the session and its
// ground truth are checked, and the correspondences suggested and validated,
// before scan.ply is written.
int RunScan(const ScanCommandOptions& o) {
  CheckOutputLocation(o.output_folder, "--out");
  std::optional<correspond::LabelledTemplate> templ;
  if (!o.template_session.empty())
    templ = correspond::LoadTemplate(o.template_session, "--template");
  const sim::Person scan = MakePerformer(o.performer);
  const std::filesystem::path scan_file = o.output_folder / "scan.ply";
  const std::filesystem::path correspondences_file = o.output_folder / "correspondences.json";
  std::optional<retarget::Correspondences> correspondences;
  if (templ) {
    const Mesh& reference = templ->reference;
    const std::vector<int>& labels = templ->labels;
    const std::vector<int> scan_labels = sim::TriangleBones(scan);
    // Size checked by SuggestScanCorrespondences before the markers are
    // picked from the labels.
    const std::vector<int> markers = labels.size() == static_cast<std::size_t>(reference.F.rows())
                                         ? TemplateMarkerTriangles(labels, o.markers_per_segment)
                                         : std::vector<int>{};
    std::vector<std::string> notes;
    correspondences = retarget::SuggestScanCorrespondences(
        {&reference, &labels, templ->reference_file.string(), templ->labels_file.string()},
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
