// Mask codecs of the wire protocol: run-length (our own format, wire.h) and
// PNG. Decoders check everything before they allocate.
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/net/wire.h"

namespace scanimate::net {
namespace {

void CheckMask(const cv::Mat& mask) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw InputError("wire: a mask must be a non-empty CV_8UC1 image");
  if (mask.cols > kMaxImageSide || mask.rows > kMaxImageSide)
    throw InputError("wire: mask " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                     " is over the limit of " + std::to_string(kMaxImageSide) + " a side");
}

void AppendVarint(std::uint64_t value, Bytes* out) {
  while (value >= 0x80) {
    out->push_back(static_cast<std::uint8_t>(value | 0x80));
    value >>= 7;
  }
  out->push_back(static_cast<std::uint8_t>(value));
}

// Reads one varint at `*pos`; false if truncated, longer than 5 bytes or
// over-long (a zero last byte after others).
bool ReadVarint(ByteView data, std::size_t* pos, std::uint64_t* value) {
  std::uint64_t result = 0;
  for (int i = 0; i < 5; ++i) {
    if (*pos >= data.size()) return false;
    const std::uint8_t byte = data[(*pos)++];
    result |= static_cast<std::uint64_t>(byte & 0x7f) << (7 * i);
    if (!(byte & 0x80)) {
      if (byte == 0 && i > 0) return false;  // over-long: the encoding is unique
      *value = result;
      return true;
    }
  }
  return false;
}

bool Fail(std::string* why, std::string message) {
  if (why) *why = std::move(message);
  return false;
}

bool CheckSize(int width, int height, std::string* why) {
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide)
    return Fail(why, "mask size " + std::to_string(width) + "x" + std::to_string(height) +
                         " is outside 1.." + std::to_string(kMaxImageSide));
  return true;
}

std::uint32_t ReadBigEndian32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

}  // namespace

Bytes EncodeMaskRle(const cv::Mat& mask) {
  CheckMask(mask);
  Bytes out;
  out.reserve(static_cast<std::size_t>(mask.rows) * 8);
  bool foreground = false;
  std::uint64_t run = 0;
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if ((row[x] != 0) != foreground) {
        AppendVarint(run, &out);
        foreground = !foreground;
        run = 0;
      }
      ++run;
    }
  }
  AppendVarint(run, &out);
  return out;
}

bool DecodeMaskRle(ByteView data, int width, int height, cv::Mat* mask, std::string* why) {
  if (!CheckSize(width, height, why)) return false;
  const std::uint64_t total =
      static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height);
  // First pass: check the runs without allocating.
  std::uint64_t sum = 0;
  std::size_t pos = 0, runs = 0;
  while (pos < data.size()) {
    std::uint64_t run = 0;
    if (!ReadVarint(data, &pos, &run))
      return Fail(why, "RLE: truncated or over-long run length at byte " + std::to_string(pos));
    if (run == 0 && runs > 0)
      return Fail(why, "RLE: empty run " + std::to_string(runs) + " (only the first may be 0)");
    if (run > total - sum)
      return Fail(why, "RLE: runs cover more than the " + std::to_string(total) + " pixels");
    sum += run;
    ++runs;
  }
  if (sum != total)
    return Fail(
        why, "RLE: runs cover " + std::to_string(sum) + " of " + std::to_string(total) + " pixels");
  // Second pass: fill.
  cv::Mat out(height, width, CV_8UC1);
  std::uint8_t* pixels = out.ptr<std::uint8_t>(0);  // freshly allocated: continuous
  std::uint64_t at = 0;
  std::uint8_t value = 0;
  pos = 0;
  while (pos < data.size()) {
    std::uint64_t run = 0;
    ReadVarint(data, &pos, &run);
    std::memset(pixels + at, value, run);
    at += run;
    value ^= 0xff;
  }
  *mask = out;
  return true;
}

Bytes EncodeMaskPng(const cv::Mat& mask) {
  CheckMask(mask);
  cv::Mat binary;
  cv::compare(mask, 0, binary, cv::CMP_NE);  // 0/255
  // Fastest zlib level: masks compress almost as well and encode far faster.
  return EncodePng(binary, 1);
}

bool DecodeMaskPng(ByteView data, int width, int height, cv::Mat* mask, std::string* why) {
  if (!CheckSize(width, height, why)) return false;
  // Check the signature and the IHDR chunk's size before libpng allocates.
  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (data.size() < 33 || std::memcmp(data.data(), kSignature, 8) != 0 ||
      std::memcmp(data.data() + 12, "IHDR", 4) != 0)
    return Fail(why, "PNG: no PNG signature and IHDR chunk");
  if (data.size() > (1u << 30)) return Fail(why, "PNG: over 1 GiB");
  const std::uint32_t png_width = ReadBigEndian32(data.data() + 16);
  const std::uint32_t png_height = ReadBigEndian32(data.data() + 20);
  if (png_width != static_cast<std::uint32_t>(width) ||
      png_height != static_cast<std::uint32_t>(height))
    return Fail(why, "PNG: image is " + std::to_string(png_width) + "x" +
                         std::to_string(png_height) + ", the header says " + std::to_string(width) +
                         "x" + std::to_string(height));
  std::string decode_why;
  const cv::Mat decoded = DecodeImageBytes(data, ImageColour::kGrey, &decode_why);
  if (decoded.empty()) return Fail(why, decode_why);
  if (decoded.cols != width || decoded.rows != height || decoded.type() != CV_8UC1)
    return Fail(why, "PNG: decodes to another size or type than its IHDR said");
  cv::compare(decoded, 0, *mask, cv::CMP_NE);
  return true;
}

std::string_view ToString(MaskEncoding encoding) {
  switch (encoding) {
    case MaskEncoding::kRle:
      return "rle";
    case MaskEncoding::kPng:
      return "png";
  }
  return "unknown";
}

}  // namespace scanimate::net
