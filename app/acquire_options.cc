// scanimate acquire: its options (command_line.h).
#include "command_line.h"

namespace scanimate::app {

void AddAcquireOptions(CLI::App& app, AcquireCommandOptions* o) {
  CLI::App* sub = app.add_subcommand("acquire", "Run the acquire daemon of this capture host");
  sub->add_option("--config", o->config, "acquire.yaml (docs/acquire.md)")->required();
}

}  // namespace scanimate::app
