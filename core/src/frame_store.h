#pragma once
// The frame store of session format 2 (docs/sessions.md): images coded
// losslessly (a left-neighbour prediction, then zstd level 1) and appended
// to per-camera chunk files; the session's index lines say where each frame
// is. Writers append a record with one write and only then its index line,
// so every listed frame is complete after SIGKILL.
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

namespace scanimate::internal {

// Bytes between a pixel and the neighbour it is predicted from: the same
// colour channel (3 for BGR), the same Bayer colour (2), the previous pixel
// (1 for grey), or 0 for no prediction (0/255 masks, which zstd packs alone).
int PredictionStep(int image_type, bool bayer);

// `image`: continuous or not, 8-bit, any channel count. Appends the coded
// bytes (one zstd frame with its content size and checksum) to *out.
void EncodeImage(const cv::Mat& image, int prediction_step, std::string* out);

// Decodes `bytes` into *image, which the caller has allocated (rows, cols,
// type as stored). Returns false with the reason in *why when the bytes are
// corrupt, truncated or of another size.
bool DecodeImage(std::string_view bytes, int prediction_step, cv::Mat* image, std::string* why);

// folder/<stem>-000000.zst, ...
std::filesystem::path ChunkPath(const std::filesystem::path& folder, std::string_view stem,
                                std::int64_t chunk);

// Appends records to a camera's chunk files, starting a new chunk when one
// would pass kChunkLimitBytes. Not thread-safe (one per camera).
class ChunkAppender {
 public:
  static constexpr std::uint64_t kChunkLimitBytes = 1ull << 30;
  // Written-back in the background every this many bytes (sync_file_range),
  // so that dirty pages never pile up: a recorder at 100 MB/s otherwise
  // meets the kernel's dirty-page throttling, or a 1 GiB fdatasync at a
  // chunk's end, as a stall of seconds in which the cameras' buffers fill.
  static constexpr std::uint64_t kWritebackBytes = 8ull << 20;
  struct Location {
    std::int64_t chunk = 0;
    std::uint64_t offset = 0;
  };
  ChunkAppender(std::filesystem::path folder, std::string stem);
  ~ChunkAppender();
  ChunkAppender(const ChunkAppender&) = delete;
  ChunkAppender& operator=(const ChunkAppender&) = delete;

  // Writes `first` then `second` as one record (writev, retried until
  // complete). Throws InputError naming the chunk file (disk full, ...).
  Location Append(std::string_view first, std::string_view second);
  // fdatasync of the open chunk (Finish, and on rollover).
  void Sync();

 private:
  void Open(std::int64_t chunk);
  void StartWriteback();
  std::filesystem::path folder_;
  std::string stem_;
  std::int64_t chunk_ = -1;
  std::uint64_t written_back_ = 0;  // offset up to which writeback was started
  std::uint64_t size_ = 0;
  int fd_ = -1;
};

// Reads records back by location. Keeps one descriptor per chunk open;
// safe to call from several threads.
class ChunkReader {
 public:
  ChunkReader(std::filesystem::path folder, std::string stem);
  ~ChunkReader();
  ChunkReader(const ChunkReader&) = delete;
  ChunkReader& operator=(const ChunkReader&) = delete;

  // Reads `size` bytes at `offset` of `chunk` into *out. Returns false with
  // the reason ("missing", "truncated: ...") in *why.
  bool Read(std::int64_t chunk, std::uint64_t offset, std::size_t size, std::string* out,
            std::string* why) const;
  std::filesystem::path path(std::int64_t chunk) const { return ChunkPath(folder_, stem_, chunk); }

 private:
  std::filesystem::path folder_;
  std::string stem_;
  mutable std::mutex mutex_;
  mutable std::map<std::int64_t, int> fds_;
};

}  // namespace scanimate::internal
