// scanimate scan: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"
#include "performer_options.h"

namespace scanimate::app {
namespace {

// Far more than a segment's triangles could usefully hold apart.
constexpr int kMaxMarkersPerSegment = 200;

}  // namespace

void AddScanOptions(CLI::App& app, ScanCommandOptions* o) {
  CLI::App* sub = app.add_subcommand(
      "scan", "Write a generated body scan (and correspondences from a session's template)");
  sub->add_option("--out", o->output_folder, "Output folder: scan.ply (and correspondences.json)")
      ->required();
  AddPerformerOptions(sub, &o->performer);
  sub->add_option("--template", o->template_session,
                  "A simulated session, or the output folder of scanimate track: suggest "
                  "correspondences from its template onto the scan (parts that are not body, "
                  "e.g. a pedestal, are kept at rest: docs/correspondences.md)");
  sub->add_option("--markers-per-segment", o->markers_per_segment,
                  "Marker triangles per template segment")
      ->check(BoundedCount(1, kMaxMarkersPerSegment))
      ->capture_default_str();
}

}  // namespace scanimate::app
