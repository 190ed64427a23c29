// Built without FFmpeg's libraries: no video export (PNG export remains).
#include "scanimate/core/error.h"
#include "scanimate/core/session_inspect.h"

namespace scanimate {

bool VideoExportAvailable() { return false; }

std::int64_t ExportFramesAsVideo(const SessionReader&, int, const std::filesystem::path& file,
                                 Progress*) {
  throw InputError(file.string() +
                   ": video export is not built (FFmpeg's libraries were not found); give a "
                   "folder for PNG files");
}

}  // namespace scanimate
