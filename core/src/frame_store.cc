#include "frame_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zstd.h>

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "scanimate/core/error.h"

namespace scanimate::internal {
namespace fs = std::filesystem;
namespace {

// Level 1: measured against PNG on the simulator's 640x480 frames
// (docs/sessions.md): smaller than PNG level 1 at a tenth of its time.
constexpr int kZstdLevel = 1;

struct ZstdContexts {
  ZSTD_CCtx* compress = ZSTD_createCCtx();
  ZSTD_DCtx* decompress = ZSTD_createDCtx();
  ZstdContexts() {
    ZSTD_CCtx_setParameter(compress, ZSTD_c_compressionLevel, kZstdLevel);
    // A checksum per frame: a flipped bit reads as corrupt, never as pixels.
    ZSTD_CCtx_setParameter(compress, ZSTD_c_checksumFlag, 1);
    ZSTD_CCtx_setParameter(compress, ZSTD_c_contentSizeFlag, 1);
  }
  ~ZstdContexts() {
    ZSTD_freeCCtx(compress);
    ZSTD_freeDCtx(decompress);
  }
  ZstdContexts(const ZstdContexts&) = delete;
  ZstdContexts& operator=(const ZstdContexts&) = delete;
};

// One pair per thread: the recorder encodes on every camera's thread.
ZstdContexts& Contexts() {
  thread_local ZstdContexts contexts;
  return contexts;
}

// Residuals of the left-neighbour prediction, row by row (the first `step`
// bytes of a row are kept as they are). Wrapping uint8 arithmetic: exact.
void Predict(const cv::Mat& image, int step, std::vector<std::uint8_t>* residuals) {
  const std::size_t row_bytes = image.cols * image.elemSize();
  residuals->resize(row_bytes * image.rows);
  for (int y = 0; y < image.rows; ++y) {
    const std::uint8_t* in = image.ptr<std::uint8_t>(y);
    std::uint8_t* out = residuals->data() + row_bytes * y;
    for (int i = 0; i < step; ++i) out[i] = in[i];
    for (std::size_t i = step; i < row_bytes; ++i)
      out[i] = static_cast<std::uint8_t>(in[i] - in[i - step]);
  }
}

// Undoing the prediction is a prefix sum along each channel of a row
// (row[i] += row[i - kStep]), a serial chain the compiler leaves scalar. In
// 16-byte vectors: the previous vector's last kStep sums are added to the
// first kStep lanes, then log2 shifted adds spread the sums along the lanes
// of each channel. Exact (uint8 arithmetic wraps in both). Each vector waits
// on the one before it, so kRows rows go side by side (rows are independent):
// about 0.3 of the replay's decode time at 640x480 colour, against 0.55 for
// one row at a time and 0.25 more for the scalar loop.
template <int kStep, int kRows>
void UnpredictRowGroup(std::uint8_t* first_row, std::size_t row_bytes) {
  std::size_t i = kStep;
#if CV_SIMD128
  cv::v_uint8x16 previous[kRows];
  for (auto& p : previous) p = cv::v_setzero_u8();
  for (i = 0; i + 16 <= row_bytes; i += 16) {
    for (int r = 0; r < kRows; ++r) {
      std::uint8_t* at = first_row + r * row_bytes + i;
      // v_add_wrap: OpenCV's + saturates on 8-bit lanes.
      cv::v_uint8x16 sums =
          cv::v_add_wrap(cv::v_load(at), cv::v_rotate_right<16 - kStep>(previous[r]));
      sums = cv::v_add_wrap(sums, cv::v_rotate_left<kStep>(sums));
      sums = cv::v_add_wrap(sums, cv::v_rotate_left<2 * kStep>(sums));
      sums = cv::v_add_wrap(sums, cv::v_rotate_left<4 * kStep>(sums));
      if constexpr (8 * kStep < 16) sums = cv::v_add_wrap(sums, cv::v_rotate_left<8 * kStep>(sums));
      cv::v_store(at, sums);
      previous[r] = sums;
    }
  }
  i = std::max<std::size_t>(i, kStep);
#endif
  for (int r = 0; r < kRows; ++r) {
    std::uint8_t* row = first_row + r * row_bytes;
    for (std::size_t j = i; j < row_bytes; ++j)
      row[j] = static_cast<std::uint8_t>(row[j] + row[j - kStep]);
  }
}

template <int kStep>
void UnpredictRows(std::uint8_t* data, std::size_t row_bytes, int rows) {
  constexpr int kGroup = 4;
  int y = 0;
  for (; y + kGroup <= rows; y += kGroup)
    UnpredictRowGroup<kStep, kGroup>(data + row_bytes * y, row_bytes);
  for (; y < rows; ++y) UnpredictRowGroup<kStep, 1>(data + row_bytes * y, row_bytes);
}

void Unpredict(cv::Mat* image, int step) {
  const std::size_t row_bytes = image->cols * image->elemSize();
  switch (step) {
    case 0:
      return;
    case 1:
      return UnpredictRows<1>(image->data, row_bytes, image->rows);
    case 2:
      return UnpredictRows<2>(image->data, row_bytes, image->rows);
    case 3:
      return UnpredictRows<3>(image->data, row_bytes, image->rows);
    default:
      throw std::invalid_argument("frame store: prediction step " + std::to_string(step));
  }
}

void WriteAllv(int fd, std::string_view first, std::string_view second, const fs::path& path) {
  iovec parts[2] = {{const_cast<char*>(first.data()), first.size()},
                    {const_cast<char*>(second.data()), second.size()}};
  int part = 0;
  while (part < 2) {
    const ssize_t n = ::writev(fd, parts + part, 2 - part);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path.string() + ": write error: " + std::strerror(errno));
    }
    std::size_t left = static_cast<std::size_t>(n);
    while (part < 2 && left >= parts[part].iov_len) left -= parts[part++].iov_len;
    if (part < 2) {
      parts[part].iov_base = static_cast<char*>(parts[part].iov_base) + left;
      parts[part].iov_len -= left;
    }
  }
}

}  // namespace

int PredictionStep(int image_type, bool bayer) {
  if (CV_MAT_CN(image_type) == 3) return 3;
  return bayer ? 2 : 1;
}

void EncodeImage(const cv::Mat& image, int prediction_step, std::string* out) {
  thread_local std::vector<std::uint8_t> residuals;
  const std::size_t bytes = image.total() * image.elemSize();
  const void* source = image.data;
  cv::Mat continuous;
  if (prediction_step > 0) {
    Predict(image, prediction_step, &residuals);
    source = residuals.data();
  } else if (!image.isContinuous()) {
    continuous = image.clone();
    source = continuous.data;
  }
  const std::size_t begin = out->size();
  out->resize(begin + ZSTD_compressBound(bytes));
  const std::size_t n =
      ZSTD_compress2(Contexts().compress, out->data() + begin, out->size() - begin, source, bytes);
  if (ZSTD_isError(n))
    throw std::runtime_error(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
  out->resize(begin + n);
}

bool DecodeImage(std::string_view bytes, int prediction_step, cv::Mat* image, std::string* why) {
  const std::size_t expected = image->total() * image->elemSize();
  const unsigned long long content = ZSTD_getFrameContentSize(bytes.data(), bytes.size());
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN) {
    *why = "corrupt (not a zstd frame)";
    return false;
  }
  if (content != expected) {
    *why = "corrupt (holds " + std::to_string(content) + " bytes, expected " +
           std::to_string(expected) + ")";
    return false;
  }
  const std::size_t n =
      ZSTD_decompressDCtx(Contexts().decompress, image->data, expected, bytes.data(), bytes.size());
  if (ZSTD_isError(n) || n != expected) {
    *why =
        std::string("corrupt (zstd: ") + (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short") + ")";
    return false;
  }
  Unpredict(image, prediction_step);
  return true;
}

fs::path ChunkPath(const fs::path& folder, std::string_view stem, std::int64_t chunk) {
  char name[64];
  std::snprintf(name, sizeof name, "-%06lld.zst", static_cast<long long>(chunk));
  return folder / (std::string(stem) + name);
}

// ------------------------------------------------------------- appender --

ChunkAppender::ChunkAppender(fs::path folder, std::string stem)
    : folder_(std::move(folder)), stem_(std::move(stem)) {}

ChunkAppender::~ChunkAppender() {
  if (fd_ >= 0) ::close(fd_);
}

void ChunkAppender::Open(std::int64_t chunk) {
  if (fd_ >= 0) {
    Sync();
    ::close(fd_);
    fd_ = -1;
  }
  const fs::path path = ChunkPath(folder_, stem_, chunk);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  if (fd_ < 0)
    throw InputError(path.string() + ": cannot open for writing: " + std::strerror(errno));
  chunk_ = chunk;
  size_ = 0;
  written_back_ = 0;
}

ChunkAppender::Location ChunkAppender::Append(std::string_view first, std::string_view second) {
  const std::uint64_t bytes = first.size() + second.size();
  if (fd_ < 0 || (size_ > 0 && size_ + bytes > kChunkLimitBytes)) Open(chunk_ + 1);
  const Location location{chunk_, size_};
  WriteAllv(fd_, first, second, ChunkPath(folder_, stem_, chunk_));
  size_ += bytes;
  if (size_ - written_back_ >= kWritebackBytes) StartWriteback();
  return location;
}

// Starts writing the new range to disk without waiting for it, and drops
// from the page cache the range before it (written back by now, started one
// range earlier; pages still in flight are left alone). Never waits, and
// advisory: a failure costs only the smoothing, and Sync reports real write
// errors.
void ChunkAppender::StartWriteback() {
  const auto begin = static_cast<off_t>(written_back_);
  ::sync_file_range(fd_, begin, static_cast<off_t>(size_ - written_back_), SYNC_FILE_RANGE_WRITE);
  if (begin > 0) {
    const auto previous =
        static_cast<off_t>(std::min<std::uint64_t>(written_back_, kWritebackBytes));
    ::posix_fadvise(fd_, begin - previous, previous, POSIX_FADV_DONTNEED);
  }
  written_back_ = size_;
}

void ChunkAppender::Sync() {
  if (fd_ >= 0 && ::fdatasync(fd_) != 0) {
    throw InputError(ChunkPath(folder_, stem_, chunk_).string() +
                     ": cannot flush to disk: " + std::strerror(errno));
  }
}

// --------------------------------------------------------------- reader --

ChunkReader::ChunkReader(fs::path folder, std::string stem)
    : folder_(std::move(folder)), stem_(std::move(stem)) {}

ChunkReader::~ChunkReader() {
  for (const auto& [chunk, fd] : fds_) {
    if (fd >= 0) ::close(fd);
  }
}

bool ChunkReader::Read(std::int64_t chunk, std::uint64_t offset, std::size_t size, std::string* out,
                       std::string* why) const {
  int fd = -1;
  {
    std::lock_guard lock(mutex_);
    auto it = fds_.find(chunk);
    if (it == fds_.end()) {
      const fs::path file = path(chunk);
      const int opened = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
      if (opened < 0) {
        *why = std::string("missing or unreadable: ") + std::strerror(errno);
        return false;
      }
      // A replay reads a camera's records in order: the kernel may read
      // ahead further (fewer, larger reads of the disk).
      ::posix_fadvise(opened, 0, 0, POSIX_FADV_SEQUENTIAL);
      it = fds_.emplace(chunk, opened).first;
    }
    fd = it->second;
  }
  out->resize(size);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, out->data() + done, size - done, offset + done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      *why = std::string("read error: ") + std::strerror(errno);
      return false;
    }
    if (n == 0) {
      *why = "truncated: the chunk ends " +
             (done > 0 ? "at byte " + std::to_string(offset + done) : std::string("before it")) +
             ", the record needs bytes " + std::to_string(offset) + ".." +
             std::to_string(offset + size);
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace scanimate::internal
