#pragma once
// A strict reader for the part of TOML that calibration files use (Pose2Sim,
// Anipose, caliscope): [table] headers, key = value lines, strings (basic and
// literal), numbers, booleans and (nested, multi-line) arrays, comments.
// Anything else (inline tables, arrays of tables, dates, multi-line strings)
// is refused with its line, never guessed at. Debian 12 packages no TOML
// library for C++ other than the unmaintained cpptoml, which CI does not
// install (docs/calibration.md).
#include <string>
#include <utility>
#include <vector>

namespace scanimate::calibration::internal {

struct TomlValue {
  enum class Kind { kString, kNumber, kBool, kArray };
  Kind kind = Kind::kNumber;
  std::string text;  // kString: the string; kNumber: the number as written
  double number = 0;
  bool boolean = false;
  std::vector<TomlValue> items;  // kArray
  int line = 0;                  // where the value starts (1-based)
};

struct TomlTable {
  std::string name;  // "" for the keys before the first header
  int line = 0;      // of the header
  std::vector<std::pair<std::string, TomlValue>> entries;  // in file order
  const TomlValue* Find(const std::string& key) const;     // null when absent
};

struct TomlDocument {
  std::vector<TomlTable> tables;  // the first is the root table ""
};

// Throws InputError "FILE:LINE: what" (`file` names the source in messages).
TomlDocument ParseToml(const std::string& text, const std::string& file);

}  // namespace scanimate::calibration::internal
