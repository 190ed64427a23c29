#include "scanimate/core/output_location.h"

#include <climits>
#include <string>
#include <system_error>

#include <unistd.h>

#include "scanimate/core/error.h"

namespace scanimate {
namespace fs = std::filesystem;

void CheckOutputLocation(const fs::path& path, std::string_view what, bool must_be_folder) {
  const std::string shown = std::string(what) + " '" + path.string() + "'";
  if (path.empty()) throw InputError(std::string(what) + ": an empty path is not a location");
  if (path.string().size() >= PATH_MAX) {
    throw InputError(std::string(what) + ": the path is " + std::to_string(path.string().size()) +
                     " bytes long, over the system's limit of " + std::to_string(PATH_MAX - 1));
  }
  for (const fs::path& part : path) {
    if (part.string().size() > NAME_MAX) {
      throw InputError(shown.substr(0, 200) + "...: a name part is " +
                       std::to_string(part.string().size()) + " bytes long, over the limit of " +
                       std::to_string(NAME_MAX));
    }
  }
  std::error_code error;
  const fs::path absolute = fs::absolute(path, error);
  if (error) throw InputError(shown + ": " + error.message());
  if (fs::exists(absolute, error)) {
    if (must_be_folder && !fs::is_directory(absolute, error)) {
      throw InputError(shown + ": exists and is not a folder");
    }
  }
  // The nearest existing ancestor (the path itself when it is a folder).
  fs::path existing = absolute;
  while (!fs::is_directory(existing, error)) {
    if (fs::exists(existing, error)) {
      throw InputError(shown + ": '" + existing.string() + "' is a file, not a folder");
    }
    if (existing == existing.root_path()) throw InputError(shown + ": no existing parent folder");
    existing = existing.parent_path();
  }
  const fs::path probe = existing / (".scanimate-probe-" + std::to_string(::getpid()));
  if (!fs::create_directory(probe, error) && error) {
    throw InputError(shown + ": cannot create anything in '" + existing.string() +
                     "': " + error.message());
  }
  fs::remove(probe, error);
}

}  // namespace scanimate
