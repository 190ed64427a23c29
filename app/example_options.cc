// scanimate example: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddExampleOptions(CLI::App& app, ExampleCommandOptions* o) {
  CLI::App* sub = app.add_subcommand(
      "example", "Write a generated retarget input: chain template, its motion, a target tube");
  sub->add_option("--out", o->output_folder, "Output folder")->required();
  sub->add_option("--segments", o->segments, "Template segments (2..64)")
      ->check(BoundedCount(2, 64))
      ->capture_default_str();
  sub->add_option("--frames", o->frames, "Frames of motion (25 fps, 1..100000)")
      ->check(BoundedCount(1, 100000))
      ->capture_default_str();
  sub->add_option("--target-triangles", o->target_triangles, "Target size (500..2000000)")
      ->check(BoundedCount(500, 2000000))
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "Motion seed")
      ->check(BoundedCount(0, 4294967295LL))
      ->capture_default_str();
}

}  // namespace scanimate::app
