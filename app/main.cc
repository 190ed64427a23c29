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

  // CLI11 reports a misspelt subcommand as "A subcommand is required"; name it.
  if (argc > 1 && argv[1][0] != '-' && runners.count(argv[1]) == 0) {
    std::string known;
    for (const auto& runner : runners) known += (known.empty() ? "" : ", ") + runner.first;
    spdlog::error("unknown subcommand '{}' (one of: {}); see scanimate --help", argv[1], known);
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
