#pragma once
// The exit codes of every `scanimate` subcommand (and of the benchmarks).
// The subcommands themselves, their options and how to add one:
// command_line.h. All logic lives in the libraries.

namespace scanimate::app {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;   // unexpected failure (a bug, or the system)
constexpr int kExitBadInput = 2;  // bad input: the message names the file, key or index

}  // namespace scanimate::app
