#include "performer_options.h"

#include "cli_checks.h"

namespace scanimate::app {

void AddPerformerOptions(CLI::App* command, PerformerChoice* choice) {
  command
      ->add_option(
          "--performer", choice->performer,
          "average | tall_slim | short_heavy | child | makehuman:RECIPE (heavy_male, slim_female, "
          "tall_muscular_male) | FILE.obj/.ply (a body standing y up, metres, in --rest-pose)")
      ->capture_default_str();
  command
      ->add_option("--triangles", choice->triangles, "Generated body's triangles (20000..500000)")
      ->check(BoundedCount(20000, 500000))
      ->capture_default_str();
  AddChoice(command, "--rest-pose", choice->rest_pose,
            {{"a", sim::RestPose::kAPose}, {"t", sim::RestPose::kTPose}},
            "Rest pose of a generated or scanned body: a (A-pose) or t (T-pose), default a");
  command->add_option("--performer-seed", choice->seed, "Random variation of the preset (0: none)")
      ->check(BoundedCount(0, 4294967295LL))
      ->capture_default_str();
  command->add_option(
      "--makehuman-dir", choice->makehuman_dir,
      "MakeHuman data folder for makehuman:RECIPE (default: $SCANIMATE_SHARED_DATA/makehuman)");
  command
      ->add_option("--makehuman-subdivisions", choice->makehuman_subdivisions,
                   "Loop steps on the MakeHuman body (0..3)")
      ->check(BoundedCount(0, 3))
      ->capture_default_str();
}

}  // namespace scanimate::app
