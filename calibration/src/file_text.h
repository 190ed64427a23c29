#pragma once
// Small file helpers the calibration sources share.
#include <filesystem>
#include <string>

namespace scanimate::calibration::internal {

// The whole file (at most 16 MiB). Throws InputError naming it.
std::string ReadFileText(const std::filesystem::path& file);
// Writes through FILE.tmp renamed into place. Throws InputError naming it.
void WriteFileAtomically(const std::filesystem::path& file, const std::string& text);
// 17 significant digits, always with a '.' or an exponent ("1088.0").
std::string FormatDouble(double value);

}  // namespace scanimate::calibration::internal
