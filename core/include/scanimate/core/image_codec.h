// PNG and JPEG in memory and on disk, 8-bit grey or BGR: the project's one
// place for image files. PNG goes through libspng, JPEG through
// libjpeg-turbo. Not OpenCV's imgcodecs: Debian builds it with GDAL, which
// loads about 140 shared libraries and costs every process that links it
// about 0.2 s at start (measured: a program linking scanimate's libraries
// started in 0.36 s, in 0.15 s without imgcodecs), and a restarted daemon
// pays it again.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace scanimate {

// What a decoder gives back: 8-bit grey (CV_8UC1) or 8-bit BGR (CV_8UC3),
// converted from whatever the file holds (palette, alpha, 16 bits).
enum class ImageColour { kGrey, kBgr };

// `image`: CV_8UC1 or CV_8UC3 (BGR). PNG at zlib `level` 0..9 (1: fast,
// what sessions and masks use); JPEG at `quality` 1..100. Throws
// InputError for another type or an empty image.
std::vector<std::uint8_t> EncodePng(const cv::Mat& image, int level = 1);
std::vector<std::uint8_t> EncodeJpeg(const cv::Mat& image, int quality);

// PNG or JPEG, told apart by their signatures. An empty Mat when the bytes
// are neither or do not decode, the reason in `why` (may be null). Images
// over `max_side` pixels on a side are refused before any allocation.
cv::Mat DecodeImageBytes(std::span<const std::uint8_t> bytes, ImageColour colour,
                         std::string* why = nullptr, int max_side = 16384);

// A PNG or JPEG file. An empty Mat when it is missing or does not decode,
// the reason in `why` (may be null).
cv::Mat ReadImageFile(const std::filesystem::path& file, ImageColour colour,
                      std::string* why = nullptr);

// Writes a PNG (level 1) or, for .jpg/.jpeg, a JPEG at quality 95, by the
// name's extension. Throws InputError naming the file when it cannot.
void WriteImageFile(const std::filesystem::path& file, const cv::Mat& image);

}  // namespace scanimate
