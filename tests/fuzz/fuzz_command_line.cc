// libFuzzer target: the whole `scanimate` command line (every subcommand's
// options, app/command_line.h) parsing an arbitrary argument vector: the
// input split at NUL bytes. Only parsing runs, never a command (the fuzz
// build does not even link them). A parse may end in success, in CLI11's
// ParseError or in InputError; anything else (another exception, a crash, a
// hang) is a bug.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "command_line.h"
#include "scanimate/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> args = {"scanimate"};
  for (std::size_t start = 0; start <= input.size();) {
    const std::size_t nul = std::min(input.find('\0', start), input.size());
    args.emplace_back(input.substr(start, nul - start));
    start = nul + 1;
  }
  std::vector<const char*> argv;
  for (const std::string& arg : args) argv.push_back(arg.c_str());

  CLI::App app{"scanimate"};
  app::CommandLineOptions options;
  app::AddCommands(app, &options);
  try {
    app::ParseCommandLine(app, static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError&) {
  } catch (const InputError& e) {
    if (std::string_view(e.what()).empty()) __builtin_trap();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "neither a ParseError nor an InputError: %s\n", e.what());
    __builtin_trap();
  }
  return 0;
}
