#pragma once
// Checks, before any work starts, that a command can create its output where
// the user asked: a failed check is bad input (InputError naming the option),
// not a filesystem error after minutes of computing. Nothing is created.
#include <filesystem>
#include <string_view>

namespace scanimate {

// Throws InputError "<what> '<path>': <reason>" unless `path` could be created
// (or, when it exists, written into): it is not empty, at most PATH_MAX bytes
// with no name part over NAME_MAX, and its nearest existing ancestor is a
// folder in which a file can be created (probed by creating and removing a
// uniquely named folder, so /proc, read-only mounts and missing permissions
// are caught). An existing `path` must be a folder when `must_be_folder`.
void CheckOutputLocation(const std::filesystem::path& path, std::string_view what,
                         bool must_be_folder = true);

}  // namespace scanimate
