#pragma once
// The --performer options shared by `scanimate sim` and `scanimate scan`: the
// command-line wiring of sim::PerformerSpec (sim/performer_spec.h), which
// turns them into a skinned body.
#include <CLI/CLI.hpp>

#include "scanimate/sim/performer_spec.h"

namespace scanimate::app {

using PerformerChoice = sim::PerformerSpec;

void AddPerformerOptions(CLI::App* command, PerformerChoice* choice);

// The body the options name; throws InputError naming the option at fault.
using sim::MakePerformer;

}  // namespace scanimate::app
