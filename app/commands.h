#pragma once
// The subcommands of the `scanimate` program. Each Add*Command registers its
// options on `app` and returns the function that runs it once parsed; the
// function returns the process exit code. All logic lives in the libraries.
#include <functional>

#include <CLI/CLI.hpp>

namespace scanimate::app {

// Exit codes of every subcommand.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;   // unexpected failure (a bug, or the system)
constexpr int kExitBadInput = 2;  // bad input: the message names the file, key or index

using CommandRunner = std::function<int()>;

CommandRunner AddRetargetCommand(CLI::App& app);
CommandRunner AddExampleCommand(CLI::App& app);
CommandRunner AddSimCommand(CLI::App& app);
CommandRunner AddScanCommand(CLI::App& app);
CommandRunner AddAcquireCommand(CLI::App& app);
CommandRunner AddRecordCommand(CLI::App& app);
CommandRunner AddTrackCommand(CLI::App& app);

}  // namespace scanimate::app
