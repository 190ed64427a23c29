#pragma once
// One daemon of a live run as a child process: started with its output in a
// log file, signalled, waited for with a bound, killed if it will not stop.
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace scanimate::live::internal {

// This process's environment for a daemon: with OMP_WAIT_POLICY=PASSIVE
// unless it is set already.
std::vector<std::string> DaemonEnvironment();

class DaemonProcess {
 public:
  // `name` is what log lines and errors call it ("tracker").
  DaemonProcess(std::string name, std::vector<std::string> arguments, std::filesystem::path log);
  ~DaemonProcess();  // kills a process still running (and reaps it)
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;

  // Starts (again, after an exit) the process. Throws std::runtime_error
  // when fork fails; an exec that fails shows as exit code 127.
  void Start();
  // True while the process runs; reaps it once it has exited.
  bool Running();
  // The exit code once it has exited (128 + N for signal N), else nullopt.
  std::optional<int> exit_code() const { return exit_code_; }
  // Sends `signal_number` (nothing when not running).
  void Signal(int signal_number);
  // SIGTERM, then waits up to `limit`; SIGKILL after that. The exit code.
  int Stop(std::chrono::milliseconds limit);
  // The last non-empty line of its log (for an error message).
  std::string LastLogLine() const;

  const std::string& name() const { return name_; }
  const std::filesystem::path& log() const { return log_; }
  pid_t pid() const { return pid_; }
  int starts() const { return starts_; }

 private:
  std::string name_;
  std::vector<std::string> arguments_;
  std::filesystem::path log_;
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
  int starts_ = 0;
};

}  // namespace scanimate::live::internal
