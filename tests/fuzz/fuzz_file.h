#pragma once
// For the fuzz targets of file readers, which take a path: each input is
// written to a file in this process's own scratch folder (under TMPDIR),
// which the reader then reads. A reader may refuse any input only with
// scanimate::InputError (the policy: bad input -> exit 2); any other
// exception escaping it is a bug, reported to libFuzzer as a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "scanimate/core/error.h"

namespace scanimate::fuzz {

// (Never destroyed, so the exit handler can still use it.)
inline const std::filesystem::path& ScratchFolder() {
  static const std::filesystem::path* const folder = [] {
    const auto* f = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                              ("scanimate_fuzz_" + std::to_string(::getpid())));
    std::filesystem::create_directories(*f);
    std::atexit([] {
      std::error_code error;
      std::filesystem::remove_all(ScratchFolder(), error);
    });
    return f;
  }();
  return *folder;
}

inline void WriteFile(const std::filesystem::path& file, std::string_view bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Runs `read` and sorts its outcome: success or InputError are fine,
// anything else aborts with the exception's message.
template <typename Read>
void ExpectOnlyInputErrors(Read&& read) {
  try {
    read();
  } catch (const scanimate::InputError& e) {
    if (std::string_view(e.what()).empty()) {
      std::fputs("an InputError without a message\n", stderr);
      __builtin_trap();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "not an InputError: %s\n", e.what());
    __builtin_trap();
  }
}

}  // namespace scanimate::fuzz
