#pragma once
// File helpers shared inside core: atomic replacement and unique temporary
// names. Errors are InputError naming the destination file.
#include <filesystem>
#include <string>
#include <string_view>

namespace scanimate::internal {

// A unique temporary name beside `path` (same folder, so rename is atomic).
std::filesystem::path TemporaryPathBeside(const std::filesystem::path& path);

enum class Durability {
  kProcessCrash,  // survives the process being killed (rename only)
  kPowerLoss,     // also fsyncs the data before the rename
};

// Writes `bytes` to a temporary file beside `path` and renames it over
// `path`: a reader sees the old file or the whole new one, never a part.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes,
                         Durability durability = Durability::kPowerLoss);

// Appends `line` with one write(2) to an open descriptor: a killed process
// leaves either the whole line or none of it.
void AppendLine(int fd, std::string_view line, const std::filesystem::path& path_for_errors);

}  // namespace scanimate::internal
