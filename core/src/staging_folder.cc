#include "scanimate/core/staging_folder.h"

#include <cerrno>
#include <cstdlib>
#include <string>
#include <system_error>

#include <signal.h>
#include <unistd.h>

namespace scanimate {
namespace fs = std::filesystem;

void RemoveAbandonedStaging(const fs::path& output_folder) {
  std::error_code error;
  if (!fs::is_directory(output_folder, error)) return;
  for (const auto& entry : fs::directory_iterator(output_folder, error)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(kStagingPrefix)) continue;
    const std::string digits = name.substr(kStagingPrefix.size());
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(digits.c_str(), nullptr, 10);
    // Our own PID cannot be a live run (ours is not created yet): a leftover
    // from a process that had it before.
    const bool gone =
        pid == ::getpid() || (::kill(static_cast<pid_t>(pid), 0) == -1 && errno == ESRCH);
    if (gone) fs::remove_all(entry.path(), error);
  }
}

StagingFolder::StagingFolder(const fs::path& output_folder)
    : path_(output_folder / (std::string(kStagingPrefix) + std::to_string(::getpid()))) {
  fs::create_directories(path_);
}

StagingFolder::~StagingFolder() {
  std::error_code ignored;
  fs::remove_all(path_, ignored);
}

CreatedFolder::CreatedFolder(const fs::path& path) : path_(path), created_(!fs::exists(path)) {
  fs::create_directories(path_);
}

CreatedFolder::~CreatedFolder() {
  std::error_code ignored;
  if (created_ && !kept_ && fs::is_empty(path_, ignored)) fs::remove(path_, ignored);
}

}  // namespace scanimate
