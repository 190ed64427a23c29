#include "file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "scanimate/core/error.h"

namespace scanimate::internal {
namespace {

[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

void WriteAll(int fd, std::string_view bytes) {
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category());
    }
    written += static_cast<std::size_t>(n);
  }
}

}  // namespace

std::filesystem::path TemporaryPathBeside(const std::filesystem::path& path) {
  static std::atomic<int> counter{0};
  std::filesystem::path temporary = path;
  temporary += ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  return temporary;
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes,
                         Durability durability) {
  const std::filesystem::path temporary = TemporaryPathBeside(path);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    Fail(path, "cannot create temporary file " + temporary.filename().string() + ": " +
                   std::strerror(errno));
  }
  auto fail = [&](const char* what, int error) {
    ::close(fd);
    ::unlink(temporary.c_str());
    Fail(path, std::string(what) + ": " + std::strerror(error));
  };
  try {
    WriteAll(fd, bytes);
  } catch (const std::system_error& e) {
    fail("write error", e.code().value());
  }
  if (durability == Durability::kPowerLoss && ::fsync(fd) != 0) fail("cannot flush to disk", errno);
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    Fail(path, std::string("write error on close: ") + std::strerror(error));
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    ::unlink(temporary.c_str());
    Fail(path, "cannot rename the temporary file into place: " + ec.message());
  }
}

void AppendLine(int fd, std::string_view line, const std::filesystem::path& path_for_errors) {
  try {
    WriteAll(fd, line);
  } catch (const std::system_error& e) {
    Fail(path_for_errors, std::string("write error: ") + e.code().message());
  }
}

}  // namespace scanimate::internal
