#include "daemon_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace scanimate::live::internal {

DaemonProcess::DaemonProcess(std::string name, std::vector<std::string> arguments,
                             std::filesystem::path log)
    : name_(std::move(name)), arguments_(std::move(arguments)), log_(std::move(log)) {}

DaemonProcess::~DaemonProcess() {
  if (Running()) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

std::vector<std::string> DaemonEnvironment() {
  std::vector<std::string> environment;
  bool wait_policy = false;
  for (char** variable = environ; *variable != nullptr; ++variable) {
    environment.emplace_back(*variable);
    wait_policy = wait_policy || environment.back().rfind("OMP_WAIT_POLICY=", 0) == 0;
  }
  // Idle OpenMP threads sleep instead of spinning: the daemons share the
  // cores, and a retarget daemon's spinning threads took the tracker's
  // (docs/live.md, "CPU"). A value the user set is kept.
  if (!wait_policy) environment.emplace_back("OMP_WAIT_POLICY=PASSIVE");
  return environment;
}

void DaemonProcess::Start() {
  if (Running()) return;
  // Everything the child needs is prepared before fork: after it, only
  // async-signal-safe calls.
  std::vector<char*> argv;
  for (std::string& argument : arguments_) argv.push_back(argument.data());
  argv.push_back(nullptr);
  std::vector<std::string> environment = DaemonEnvironment();
  std::vector<char*> envp;
  envp.reserve(environment.size() + 1);
  for (std::string& variable : environment) envp.push_back(variable.data());
  envp.push_back(nullptr);
  const int log_fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0)
    throw std::runtime_error(log_.string() + ": cannot create: " + std::strerror(errno));
  const pid_t pid = fork();
  if (pid < 0) {
    ::close(log_fd);
    throw std::runtime_error("starting " + name_ + ": fork: " + std::strerror(errno));
  }
  if (pid == 0) {
    dup2(log_fd, STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  ::close(log_fd);
  pid_ = pid;
  exit_code_.reset();
  ++starts_;
}

bool DaemonProcess::Running() {
  if (pid_ < 0) return false;
  int status = 0;
  const pid_t done = waitpid(pid_, &status, WNOHANG);
  if (done == 0) return true;
  if (done == pid_) {
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  } else {
    exit_code_ = -1;  // not our child any more (cannot happen unless reaped elsewhere)
  }
  pid_ = -1;
  return false;
}

void DaemonProcess::Signal(int signal_number) {
  if (Running()) kill(pid_, signal_number);
}

int DaemonProcess::Stop(std::chrono::milliseconds limit) {
  Signal(SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (Running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (Running()) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    exit_code_ = 128 + SIGKILL;
    pid_ = -1;
  }
  return exit_code_.value_or(-1);
}

std::string DaemonProcess::LastLogLine() const {
  std::ifstream in(log_);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

}  // namespace scanimate::live::internal
