#pragma once
// The command lines of the benchmarks: parsed with CLI11 and checked with the
// app's validators (app/cli_checks.h), with the app's exit codes
// (app/commands.h): 0 ok, 2 bad input, 1 unexpected failure.
#include <functional>
#include <string>
#include <vector>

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

// The benchmarks' last line is one JSON object of arrays, a value per case.
// A number printed with `format` (printf), "null" when not finite (JSON has
// no NaN or infinity).
std::string JsonNumber(double value, const char* format);
// "[field(case 0), field(case 1), ...]", each element already JSON text.
template <typename Case, typename Field>
std::string JsonArray(const std::vector<Case>& cases, Field field) {
  std::string text = "[";
  for (std::size_t i = 0; i < cases.size(); ++i) text += (i ? ", " : "") + field(cases[i]);
  return text + "]";
}

}  // namespace scanimate::bench
