#pragma once
// What the OBJ (obj_io.cc) and PLY (ply_io.cc) readers and writers share;
// mesh_io.cc chooses between them. Text formats tokenize with text_tokens.h.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::internal {

// InputError "<file>: <what>" and "<file>: line N: <what>".
[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& what);
[[noreturn]] void FailLine(const std::filesystem::path& path, std::size_t line,
                           const std::string& what);

std::string ReadWholeFile(const std::filesystem::path& path);

// Fan triangulation of one polygon: (p0, p[i], p[i+1]).
void AppendFan(const int* polygon, std::size_t count, std::vector<int>* triangles);
Triangles ToTriangles(const std::vector<int>& indices);

void AppendFormatted(std::string* out, const char* format, double x, double y, double z);
void AppendFormatted(std::string* out, const char* format, long a, long b, long c);

// The formats, from and to the whole file's bytes. `group` (OBJ) keeps only
// that group's faces and the vertices they use; null keeps all.
Mesh ParseObj(const std::filesystem::path& path, std::string_view text, const std::string* group);
std::string ObjText(const Mesh& mesh);
Mesh ParsePly(const std::filesystem::path& path, std::string_view text);
std::string PlyAsciiText(const Mesh& mesh);
std::string PlyBinaryBytes(const Mesh& mesh);

template <typename T>
T LoadLittleEndian(const char* bytes) {
  if constexpr (sizeof(T) == 1) {
    T value;
    std::memcpy(&value, bytes, 1);
    return value;
  } else {
    using Bits =
        std::conditional_t<sizeof(T) == 2, std::uint16_t,
                           std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    Bits bits;
    std::memcpy(&bits, bytes, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) {
      if constexpr (sizeof(T) == 2) bits = __builtin_bswap16(bits);
      if constexpr (sizeof(T) == 4) bits = __builtin_bswap32(bits);
      if constexpr (sizeof(T) == 8) bits = __builtin_bswap64(bits);
    }
    return std::bit_cast<T>(bits);
  }
}

template <typename T>
void AppendLittleEndian(T value, std::string* out) {
  char bytes[sizeof(T)];
  if constexpr (sizeof(T) == 1) {
    std::memcpy(bytes, &value, 1);
  } else {
    using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    Bits bits = std::bit_cast<Bits>(value);
    if constexpr (std::endian::native == std::endian::big) {
      if constexpr (sizeof(T) == 4) bits = __builtin_bswap32(bits);
      if constexpr (sizeof(T) == 8) bits = __builtin_bswap64(bits);
    }
    std::memcpy(bytes, &bits, sizeof(T));
  }
  out->append(bytes, sizeof(T));
}

}  // namespace scanimate::internal
