#pragma once
// Starting a real program (a daemon) from a test as its own process.
#include <fcntl.h>
#include <sys/types.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

namespace scanimate::test_support {

// Starts `arguments` (argv[0] a path) as a child process and returns its
// pid; with a `log`, its stdout and stderr go there. An exec that fails
// exits 127.
inline pid_t SpawnLogged(const std::vector<std::string>& arguments,
                         const std::filesystem::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!log.empty()) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> argv;
    for (const std::string& argument : arguments)
      argv.push_back(const_cast<char*>(argument.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

}  // namespace scanimate::test_support
