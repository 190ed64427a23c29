#pragma once
// The command lines of the benchmarks: parsed with CLI11 and checked with the
// app's validators (app/cli_checks.h), with the app's exit codes
// (app/commands.h): 0 ok, 2 bad input, 1 unexpected failure.
#include <functional>

#include <CLI/CLI.hpp>

#include "cli_checks.h"
#include "commands.h"

namespace scanimate::bench {

using app::AddChoice;
using app::BoundedCount;
using app::FiniteNumber;

// Parses the command line into the options registered on `cli`, then runs
// `run` and returns its exit code. A parse error or an InputError is one line
// on stderr ("<name>: <message>") and exit 2; any other exception is one line
// and exit 1. --help prints the usage and exits 0.
int ParseAndRun(CLI::App& cli, int argc, char** argv, const std::function<int()>& run);

}  // namespace scanimate::bench
