#include "scanimate/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>

namespace scanimate {
namespace {

constexpr int kBarWidth = 30;
constexpr std::chrono::milliseconds kRedrawInterval(100);

}  // namespace

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)),
      total_(total),
      terminal_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {
  Draw(false);
}

Progress::~Progress() {
  if (!finished_) Done();
}

void Progress::Advance(std::size_t steps) {
  if (finished_) return;
  done_ += steps;
  Draw(false);
}

void Progress::Done() {
  if (finished_) return;
  Draw(true);
  finished_ = true;
}

void Progress::Draw(bool final) {
  const auto now = std::chrono::steady_clock::now();
  const std::size_t shown = std::min(done_, total_);
  const double fraction = total_ == 0 ? 1.0 : static_cast<double>(shown) / total_;
  const double seconds = std::chrono::duration<double>(now - start_).count();
  if (terminal_) {
    if (!final && now - last_draw_ < kRedrawInterval && done_ != 0) return;
    last_draw_ = now;
    const int filled = static_cast<int>(fraction * kBarWidth);
    const std::string bar = std::string(filled, '#') + std::string(kBarWidth - filled, ' ');
    std::fprintf(stderr, "\r%s [%s] %zu/%zu %.1f s%s", label_.c_str(), bar.c_str(), shown, total_,
                 seconds, final ? "\n" : "");
    std::fflush(stderr);
    return;
  }
  const int percent = static_cast<int>(fraction * 100);
  if (final) {
    std::fprintf(stderr, "%s: %d%% (%zu/%zu) %.1f s\n", label_.c_str(), percent, shown, total_,
                 seconds);
    return;
  }
  const int decile = percent / 10;
  if (decile > last_decile_ && decile < 10) {
    last_decile_ = decile;
    std::fprintf(stderr, "%s: %d%% (%zu/%zu)\n", label_.c_str(), decile * 10, shown, total_);
  }
}

}  // namespace scanimate
