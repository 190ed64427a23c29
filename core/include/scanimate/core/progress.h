#pragma once
// Progress of long work: a bar redrawn in place on a terminal, plain lines
// (every 10 %) otherwise, on standard error.
#include <chrono>
#include <cstddef>
#include <string>

namespace scanimate {

class Progress {
 public:
  Progress(std::string label, std::size_t total);
  ~Progress();
  void Advance(std::size_t steps = 1);
  void Done();

 private:
  void Draw(bool final);

  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool terminal_;
  bool finished_ = false;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace scanimate
