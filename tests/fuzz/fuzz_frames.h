#pragma once
// How a fuzz input becomes the frames of one wire message (and back, for the
// seed corpus): frames one after another, each a 4-byte little-endian length
// then its bytes; a length running past the end takes what remains. At most
// 8 frames; the topic is the decoder's own (it is checked first and would
// otherwise hide everything behind it).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace scanimate::net::fuzz {

inline std::vector<std::span<const std::uint8_t>> SplitFrames(const std::uint8_t* data,
                                                              std::size_t size) {
  std::vector<std::span<const std::uint8_t>> frames;
  std::size_t pos = 0;
  while (pos + 4 <= size && frames.size() < 8) {
    std::size_t length = std::size_t{data[pos]} | (std::size_t{data[pos + 1]} << 8) |
                         (std::size_t{data[pos + 2]} << 16) | (std::size_t{data[pos + 3]} << 24);
    pos += 4;
    length = std::min(length, size - pos);
    frames.emplace_back(data + pos, length);
    pos += length;
  }
  return frames;
}

inline std::vector<std::uint8_t> JoinFrames(const std::vector<std::vector<std::uint8_t>>& frames) {
  std::vector<std::uint8_t> out;
  for (const auto& frame : frames) {
    const std::size_t n = frame.size();
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
    out.insert(out.end(), frame.begin(), frame.end());
  }
  return out;
}

// The RLE target's input: 2 bytes width, 2 bytes height (each 1 + value %
// 512, little-endian), then the RLE bytes.
inline constexpr int kRleSideModulus = 512;

}  // namespace scanimate::net::fuzz
