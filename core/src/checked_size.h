#pragma once
// Sizes computed from counts a file declares, without wrapping: a header
// must not be able to make a huge size look small.
#include <cstdint>
#include <optional>

namespace scanimate::internal {

// a * b, or nothing when it does not fit in 64 bits.
inline std::optional<std::uint64_t> CheckedMultiply(std::uint64_t a, std::uint64_t b) {
  std::uint64_t product;
  if (__builtin_mul_overflow(a, b, &product)) return std::nullopt;
  return product;
}

// a + b, or nothing when it does not fit in 64 bits.
inline std::optional<std::uint64_t> CheckedAdd(std::uint64_t a, std::uint64_t b) {
  std::uint64_t sum;
  if (__builtin_add_overflow(a, b, &sum)) return std::nullopt;
  return sum;
}

}  // namespace scanimate::internal
