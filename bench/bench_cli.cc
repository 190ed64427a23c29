#include "bench_cli.h"

#include <cmath>
#include <cstdio>
#include <exception>

#include "scanimate/core/error.h"

namespace scanimate::bench {

int ParseAndRun(CLI::App& cli, int argc, char** argv, const std::function<int()>& run) {
  const std::string name = cli.get_name();
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
    return app::kExitBadInput;
  }
  try {
    return run();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
    return app::kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: failed: %s\n", name.c_str(), e.what());
    return app::kExitFailure;
  }
}

std::string JsonNumber(double value, const char* format) {
  if (!std::isfinite(value)) return "null";
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

}  // namespace scanimate::bench
