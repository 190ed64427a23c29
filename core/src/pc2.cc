#include "scanimate/core/pc2.h"

#include "checked_size.h"
#include "file_util.h"

#include <unistd.h>

#include <atomic>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>

#include "scanimate/core/error.h"

namespace scanimate {
namespace {

constexpr char kMagic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
constexpr std::size_t kHeaderSize = 32;
constexpr std::streamoff kSamplesOffset = 28;

template <typename T>
T LoadLe(const char* p) {
  static_assert(sizeof(T) == 4);
  std::uint32_t bits;
  std::memcpy(&bits, p, 4);
  if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
  return std::bit_cast<T>(bits);
}

template <typename T>
void StoreLe(T value, char* p) {
  static_assert(sizeof(T) == 4);
  auto bits = std::bit_cast<std::uint32_t>(value);
  if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
  std::memcpy(p, &bits, 4);
}

[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

// A failed stream write, with the system's reason when it left one (callers
// clear errno before writing).
[[noreturn]] void FailWrite(const std::filesystem::path& path, const std::string& what) {
  const int error = errno;
  Fail(path, what + (error != 0 ? std::string(": ") + std::strerror(error) : std::string()));
}

}  // namespace

PointCache ReadPc2(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) Fail(path, "cannot read size: " + ec.message());
  if (size < kHeaderSize) {
    Fail(path, "not a PC2 file: " + std::to_string(size) + " bytes, shorter than the " +
                   std::to_string(kHeaderSize) + "-byte header");
  }
  char header[kHeaderSize];
  if (!in.read(header, kHeaderSize)) Fail(path, "cannot read the header");
  if (std::memcmp(header, kMagic, sizeof(kMagic)) != 0) {
    Fail(path, "not a PC2 file: the header does not start with \"POINTCACHE2\"");
  }
  const auto version = LoadLe<std::int32_t>(header + 12);
  const auto points = LoadLe<std::int32_t>(header + 16);
  const auto start_frame = LoadLe<float>(header + 20);
  const auto sample_rate = LoadLe<float>(header + 24);
  const auto samples = LoadLe<std::int32_t>(header + 28);
  if (version != 1) Fail(path, "unsupported PC2 version " + std::to_string(version) + " (not 1)");
  if (points <= 0) Fail(path, "bad point count " + std::to_string(points) + " in the header");
  if (samples < 0) Fail(path, "bad sample count " + std::to_string(samples) + " in the header");
  if (!std::isfinite(start_frame) || !std::isfinite(sample_rate)) {
    Fail(path, "non-finite start frame or sample rate in the header");
  }
  // points x samples x 12 can pass 2^64: a wrapped size must not match.
  const std::uint64_t frame_bytes = static_cast<std::uint64_t>(points) * 12;
  const auto data_bytes =
      internal::CheckedMultiply(frame_bytes, static_cast<std::uint64_t>(samples));
  const auto expected = data_bytes ? internal::CheckedAdd(*data_bytes, kHeaderSize) : std::nullopt;
  if (!expected) {
    Fail(path, "size " + std::to_string(size) + " bytes does not match the header (" +
                   std::to_string(points) + " points x " + std::to_string(samples) +
                   " samples need more than 2^64 bytes)");
  }
  if (size != *expected) {
    Fail(path, "size " + std::to_string(size) + " bytes does not match the header (" +
                   std::to_string(points) + " points x " + std::to_string(samples) +
                   " samples need " + std::to_string(*expected) + " bytes)" +
                   (size < *expected ? ": truncated" : ""));
  }

  PointCache cache;
  cache.num_points = points;
  cache.start_frame = start_frame;
  cache.sample_rate = sample_rate;
  cache.frames.reserve(samples);
  std::string buffer(frame_bytes, '\0');
  for (int s = 0; s < samples; ++s) {
    if (!in.read(buffer.data(), static_cast<std::streamsize>(frame_bytes))) {
      Fail(path, "read error in sample " + std::to_string(s));
    }
    Vertices V(points, 3);
    for (int p = 0; p < points; ++p) {
      for (int k = 0; k < 3; ++k) {
        const float value = LoadLe<float>(buffer.data() + 12 * p + 4 * k);
        if (!std::isfinite(value)) {
          Fail(path, "sample " + std::to_string(s) + ", point " + std::to_string(p) +
                         ": non-finite coordinate");
        }
        V(p, k) = value;
      }
    }
    cache.frames.push_back(std::move(V));
  }
  return cache;
}

Pc2Writer::Pc2Writer(const std::filesystem::path& path, int num_points, float start_frame,
                     float sample_rate)
    : path_(path), temporary_path_(internal::TemporaryPathBeside(path)), num_points_(num_points) {
  if (num_points <= 0) {
    throw std::invalid_argument("Pc2Writer: num_points must be positive, got " +
                                std::to_string(num_points));
  }
  out_.open(temporary_path_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    Fail(path_, "cannot create temporary file " + temporary_path_.filename().string() + ": " +
                    std::strerror(errno));
  }
  char header[kHeaderSize];
  std::memcpy(header, kMagic, sizeof(kMagic));
  StoreLe<std::int32_t>(1, header + 12);
  StoreLe<std::int32_t>(num_points, header + 16);
  StoreLe<float>(start_frame, header + 20);
  StoreLe<float>(sample_rate, header + 24);
  StoreLe<std::int32_t>(0, header + 28);
  errno = 0;
  out_.write(header, kHeaderSize);
  if (!out_) FailWrite(path_, "write error");
}

Pc2Writer::~Pc2Writer() {
  if (finished_) return;
  out_.close();
  std::error_code ignored;
  std::filesystem::remove(temporary_path_, ignored);
}

void Pc2Writer::Append(const Vertices& V) {
  if (finished_) throw std::logic_error("Pc2Writer::Append after Finish");
  if (V.rows() != num_points_) {
    throw std::invalid_argument("Pc2Writer::Append: " + std::to_string(V.rows()) +
                                " vertices, the cache has " + std::to_string(num_points_));
  }
  std::string buffer(static_cast<std::size_t>(num_points_) * 12, '\0');
  for (int p = 0; p < num_points_; ++p) {
    for (int k = 0; k < 3; ++k) {
      const float value = static_cast<float>(V(p, k));
      if (!std::isfinite(value)) {
        throw std::invalid_argument("Pc2Writer::Append: vertex " + std::to_string(p) +
                                    " is not finite in float32");
      }
      StoreLe<float>(value, buffer.data() + 12 * p + 4 * k);
    }
  }
  errno = 0;
  out_.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  if (!out_) FailWrite(path_, "write error in sample " + std::to_string(num_samples_));
  ++num_samples_;
}

void Pc2Writer::Finish() {
  if (finished_) return;
  char samples[4];
  StoreLe<std::int32_t>(num_samples_, samples);
  errno = 0;
  out_.seekp(kSamplesOffset);
  out_.write(samples, 4);
  out_.flush();
  if (!out_) FailWrite(path_, "write error while finishing");
  out_.close();
  if (!out_) FailWrite(path_, "write error while closing");
  std::error_code ec;
  std::filesystem::rename(temporary_path_, path_, ec);
  if (ec) Fail(path_, "cannot rename the temporary file into place: " + ec.message());
  finished_ = true;
}

}  // namespace scanimate
