// scanimate: one program, one subcommand per job. See README.md.
#include <exception>
#include <map>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <opencv2/core/utils/logger.hpp>

#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/sim_camera.h"

int main(int argc, char** argv) {
  using namespace scanimate::app;
  auto logger = spdlog::stderr_color_mt("scanimate");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^%l%$: %v");
  // OpenCV's own "[ WARN ]" lines (imread of a missing file, say) would come
  // before, and repeat, the one error line the command itself reports.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  scanimate::sim::RegisterSimCameraBackend();  // sim:// cameras (acquire, record)

  CLI::App app{"scanimate: marker-less capture, tracking and motion transfer onto body scans"};
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "More log output");

  std::map<std::string, CommandRunner> runners;
  runners["retarget"] = AddRetargetCommand(app);
  runners["example"] = AddExampleCommand(app);
  runners["sim"] = AddSimCommand(app);
  runners["scan"] = AddScanCommand(app);
  runners["acquire"] = AddAcquireCommand(app);
  runners["record"] = AddRecordCommand(app);
  runners["track"] = AddTrackCommand(app);

  // CLI11 reports a misspelt subcommand, or an unknown option before it, as
  // "A subcommand is required"; name what is wrong instead.
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (runners.count(argument) != 0) break;
    if (argument == "-h" || argument == "--help" || argument == "-v" || argument == "--verbose")
      continue;
    if (argument.rfind('-', 0) == 0) {
      spdlog::error(
          "unknown option '{}' (the options before a subcommand are --help and "
          "--verbose); see scanimate --help",
          argument);
      return kExitBadInput;
    }
    std::string known;
    for (const auto& runner : runners) known += (known.empty() ? "" : ", ") + runner.first;
    spdlog::error("unknown subcommand '{}' (one of: {}); see scanimate --help", argument, known);
    return kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  if (verbose) spdlog::set_level(spdlog::level::debug);
  for (const CLI::App* sub : app.get_subcommands()) {
    try {
      return runners.at(sub->get_name())();
    } catch (const scanimate::InputError& e) {
      spdlog::error("{}", e.what());
      return kExitBadInput;
    } catch (const std::exception& e) {
      spdlog::error("{} failed: {}", sub->get_name(), e.what());
      return kExitFailure;
    }
  }
  return kExitFailure;
}
