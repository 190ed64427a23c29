#pragma once
// Calibration files of other tools, read into and written from the project's
// Calibration (core/camera.h: metres, world y up, OpenCV camera frame and
// pixels). Each format's units and axes are in docs/calibration.md; every
// reader checks what it reads (InputError "FILE:LINE: what").
//
//   format      file                       lengths  world up  rotation
//   scanimate   calibration.yaml           m        y         3x3 cam_from_world
//   pose2sim    Calib*.toml                m        z         Rodrigues cam_from_world
//   anipose     calibration.toml           mm       kept      Rodrigues cam_from_world
//   caliscope   *.toml with `port` keys    m        kept      Rodrigues cam_from_world
//   qualisys    *.qca.txt (XML)            mm       z         world_from_cam, camera y up, z back
//   easymocap   intri.yml + extri.yml      m        z         Rodrigues and 3x3 cam_from_world
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "scanimate/core/camera.h"

namespace scanimate::calibration {

enum class CalibrationFormat { kScanimate, kPose2Sim, kAnipose, kCaliscope, kQualisys, kEasyMocap };

std::string_view FormatName(CalibrationFormat format);  // "scanimate", "pose2sim", ...
// Throws InputError naming `where` on an unknown name.
CalibrationFormat ParseFormatName(std::string_view name, std::string_view where);

// The format of a path by its name (and, for a .toml, its keys): a folder or
// intri.yml/extri.yml is EasyMocap. Throws InputError when it cannot tell;
// `for_writing` judges by the name alone (the file need not exist).
CalibrationFormat DetectFormat(const std::filesystem::path& path, bool for_writing = false);

enum class WorldUp { kY, kZ, kKeep };

struct FormatOptions {
  // The foreign file's world up axis; empty: the format's (table above).
  // kZ turns a z-up world into the project's y-up one (x kept, z -> y,
  // y -> -z) on reading, and back on writing; kY and kKeep change nothing.
  std::optional<WorldUp> world_up;
  // The foreign file's length unit in metres; empty: the format's.
  std::optional<double> length_unit_m;
  bool IsValid(std::string* why) const;
};

// The rotation taking the foreign world's axes to the project's
// (x_ours = A x_foreign): identity for y up, the z-up turn otherwise.
Eigen::Matrix3d OursFromForeignWorld(WorldUp up);
WorldUp DefaultWorldUp(CalibrationFormat format);
double DefaultLengthUnit(CalibrationFormat format);  // metres per file unit

// Reads `path` (EasyMocap: intri.yml, extri.yml, or their folder).
Calibration ImportCalibration(const std::filesystem::path& path, CalibrationFormat format,
                              const FormatOptions& options = {});
// Writes `calibration` (EasyMocap: a folder, or intri.yml with extri.yml
// beside it), through a temporary file renamed into place. Throws
// InputError naming the file when it cannot be written.
void ExportCalibration(const std::filesystem::path& path, const Calibration& calibration,
                       CalibrationFormat format, const FormatOptions& options = {});

}  // namespace scanimate::calibration
