#pragma once
// Aravis's fake GigE Vision camera (arv-fake-gv-camera-0.8, aravis-tools) as
// a child process on 127.0.0.1: the real protocol for camera tests. Only one
// can run at a time (it binds GVCP port 3956): tests using it share the ctest
// resource lock "aravis_fake_camera".
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>

namespace scanimate::test_support {

// The program's path, or "" when aravis-tools is not installed.
inline std::string FindFakeCamera() {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/usr/local/bin";
  dirs += ":/usr/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    const std::filesystem::path candidate =
        std::filesystem::path(dirs.substr(start, end - start)) / "arv-fake-gv-camera-0.8";
    if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return "";
}

// arv-fake-gv-camera-0.8 -i ADDRESS -s SERIAL as a child process.
class FakeGvCamera {
 public:
  FakeGvCamera(std::string program, std::string serial, std::string address = "127.0.0.1")
      : program_(std::move(program)), serial_(std::move(serial)), address_(std::move(address)) {}
  ~FakeGvCamera() { Kill(); }

  void Start() {
    pid_ = fork();
    if (pid_ == 0) {
      execl(program_.c_str(), program_.c_str(), "-i", address_.c_str(), "-s", serial_.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return false;
    }
    return true;
  }
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  std::string program_;
  std::string serial_;
  std::string address_;
  pid_t pid_ = -1;
};

}  // namespace scanimate::test_support
