#pragma once
// Running the real program from a test as a user would, through the shell:
// its exit code and everything it printed.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace scanimate::test_support {

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs `command` with sh (stderr joined to stdout) and waits for it.
inline RunResult RunCommand(const std::string& command) {
  RunResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), got);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// Single-quoted for the shell. (Built by append: GCC 12 warns falsely on
// "'" + string + "'" at -O3.)
inline std::string Quote(const std::filesystem::path& p) {
  std::string quoted = "'";
  quoted.append(p.string());
  quoted.push_back('\'');
  return quoted;
}

}  // namespace scanimate::test_support
