#include "command_line.h"

#include <set>
#include <string>

#include "scanimate/core/error.h"

namespace scanimate::app {

void AddCommands(CLI::App& app, CommandLineOptions* options) {
  app.require_subcommand(1);
  app.add_flag("-v,--verbose", options->verbose, "More log output");
  AddRetargetOptions(app, &options->retarget);
  AddExampleOptions(app, &options->example);
  AddSimOptions(app, &options->sim);
  AddScanOptions(app, &options->scan);
  AddAcquireOptions(app, &options->acquire);
  AddRecordOptions(app, &options->record);
  AddSessionOptions(app, &options->session);
  AddCorrespondOptions(app, &options->correspond);
  AddTrackOptions(app, &options->track);
  AddCalibrateOptions(app, &options->calibrate);
  AddStatusOptions(app, &options->status);
  AddLiveOptions(app, &options->live);
}

void ParseCommandLine(CLI::App& app, int argc, const char* const* argv) {
  std::set<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    names.insert(sub->get_name());
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (names.count(argument) != 0) break;
    if (argument == "-h" || argument == "--help" || argument == "-v" || argument == "--verbose")
      continue;
    if (argument.rfind('-', 0) == 0) {
      throw InputError("unknown option '" + argument +
                       "' (the options before a subcommand are --help and --verbose); see "
                       "scanimate --help");
    }
    std::string known;
    for (const std::string& name : names) known += (known.empty() ? "" : ", ") + name;
    throw InputError("unknown subcommand '" + argument + "' (one of: " + known +
                     "); see scanimate --help");
  }
  app.parse(argc, argv);
}

}  // namespace scanimate::app
