#pragma once
// The --performer options shared by `scanimate sim` and `scanimate scan`: a
// generated preset or a MakeHuman recipe, turned into a skinned body.
#include <cstdint>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "scanimate/sim/people.h"

namespace scanimate::app {

struct PerformerChoice {
  std::string performer = "average";  // a preset name or makehuman:RECIPE
  int triangles = 50000;              // generated bodies only
  std::string rest_pose = "a";        // a or t; generated bodies only
  std::uint32_t seed = 0;             // random variation of a preset (0: none)
  std::filesystem::path makehuman_dir;
  int makehuman_subdivisions = 1;
};

void AddPerformerOptions(CLI::App* command, PerformerChoice* choice);

// Throws InputError naming the option at fault.
sim::Person MakePerformer(const PerformerChoice& choice);

}  // namespace scanimate::app
