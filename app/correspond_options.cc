// scanimate correspond [suggest]: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddCorrespondOptions(CLI::App& app, CorrespondCommandOptions* o) {
  CLI::App* sub = app.add_subcommand(
      "correspond",
      "Mark correspondences between the template and a scan in a local web page, or suggest "
      "them (docs/correspond.md)");
  sub->require_subcommand(0, 1);
  CLI::App* suggest = sub->add_subcommand(
      "suggest", "Suggest correspondences for a scan: the template posed onto it, then matched");
  // Required when run (RunCorrespond): a required option of `correspond`
  // would also be asked of `correspond suggest`.
  for (CLI::App* command : {sub, suggest}) {
    command->add_option("--template", o->template_folder,
                        "A simulated session, or the output folder of scanimate track (required)");
    command->add_option("--scan", o->scan, "The scan, OBJ or PLY (required)");
  }
  sub->add_option("--correspondences", o->correspondences,
                  "The correspondences file: read when it exists, saved to from the page "
                  "(required)");
  sub->add_option("--listen", o->listen,
                  "HOST:PORT to serve on (port 0: any free one); loopback unless told otherwise")
      ->capture_default_str();
  sub->add_option("--web-root", o->web_root, "The built page's folder (default: the built-in one)");
  suggest->add_option("--out", o->out, "The correspondences file to write")->required();
  suggest->add_option("--anchors", o->anchors,
                      "A correspondences file of a few named pairs (head, hands, feet, pelvis) "
                      "for a scan that is not in the template's rest pose");
  suggest
      ->add_option("--markers-per-segment", o->markers_per_segment,
                   "Marker triangles suggested per template segment")
      ->check(BoundedCount(1, 200))
      ->capture_default_str();
  suggest->add_option("--posed-template", o->posed_template,
                      "Also write the template as posed onto the scan (OBJ or PLY), to look at");
  suggest->parse_complete_callback([o] { o->suggest = true; });
}

}  // namespace scanimate::app
