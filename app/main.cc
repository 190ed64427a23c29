// scanimate: one program, one subcommand per job. See README.md.
#include <cstdio>
#include <exception>
#include <functional>
#include <map>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <opencv2/core/utils/logger.hpp>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/sim_camera.h"

namespace {

int Main(int argc, char** argv) {
  using namespace scanimate::app;
  auto logger = spdlog::stderr_color_mt("scanimate");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^%l%$: %v");
  // OpenCV's own "[ WARN ]" lines (imread of a missing file, say) would come
  // before, and repeat, the one error line the command itself reports.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  scanimate::sim::RegisterSimCameraBackend();  // sim:// cameras (acquire, record)

  CLI::App app{"scanimate: marker-less capture, tracking and motion transfer onto body scans"};
  CommandLineOptions options;
  AddCommands(app, &options);
  try {
    ParseCommandLine(app, argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  } catch (const scanimate::InputError& e) {
    spdlog::error("{}", e.what());
    return kExitBadInput;
  }
  // Each subcommand's runner (command_line.h), by name.
  const std::map<std::string, std::function<int()>> runners = {
      {"retarget", [&] { return RunRetarget(options.retarget); }},
      {"example", [&] { return RunExample(options.example); }},
      {"sim", [&] { return RunSim(options.sim); }},
      {"scan", [&] { return RunScan(options.scan); }},
      {"acquire", [&] { return RunAcquire(options.acquire); }},
      {"record", [&] { return RunRecord(options.record); }},
      {"track", [&] { return RunTrack(options.track); }},
      {"session", [&] { return RunSession(options.session); }},
      {"correspond", [&] { return RunCorrespond(options.correspond); }},
      {"calibrate", [&] { return RunCalibrate(options.calibrate); }},
      {"status", [&] { return RunStatus(options.status); }},
      {"live", [&] { return RunLive(options.live); }},
  };
  if (options.verbose) spdlog::set_level(spdlog::level::debug);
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

}  // namespace

// What escapes Main (the logger's own set-up, say) is reported, not an abort.
int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "error: unexpected failure\n");
  }
  return scanimate::app::kExitFailure;
}
