#include "scanimate/core/checked_file.h"

#include <fcntl.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "file_util.h"

namespace scanimate {

namespace fs = std::filesystem;

void WriteCheckedFile(const fs::path& path, std::string_view bytes) {
  // One context per thread, kept: the tracker rewrites its state file every
  // frame. Level 1: incompressible blocks (float factors) are stored raw and
  // read at memory speed.
  struct Context {
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    Context() {
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 1);
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 1);
    }
    ~Context() { ZSTD_freeCCtx(cctx); }
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;
  };
  thread_local Context context;
  std::string frame(ZSTD_compressBound(bytes.size()), '\0');
  const std::size_t n =
      ZSTD_compress2(context.cctx, frame.data(), frame.size(), bytes.data(), bytes.size());
  if (ZSTD_isError(n))
    throw std::runtime_error(path.string() + ": zstd compression failed: " + ZSTD_getErrorName(n));
  frame.resize(n);
  // Renamed into place without an fsync: after a power loss the checksum
  // refuses what the disk lost, and a cache is only made again.
  internal::WriteFileAtomically(path, frame, internal::Durability::kProcessCrash);
}

struct CheckedFileReader::State {
  int fd = -1;
  ZSTD_DCtx* context = nullptr;
  // A reused megabyte: the content goes straight to the caller's buffers.
  std::string buffer = std::string(1 << 20, '\0');
  ZSTD_inBuffer input{nullptr, 0, 0};
  std::uint64_t remaining = 0;
  bool frame_done = false;
  std::string why;

  ~State() {
    if (fd >= 0) ::close(fd);
    ZSTD_freeDCtx(context);
  }

  bool Fail(std::string what) {
    if (why.empty()) why = std::move(what);
    return false;
  }

  bool Refill() {
    for (;;) {
      const ssize_t n = ::read(fd, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return Fail(std::string("read error: ") + std::strerror(errno));
      if (n == 0) return Fail("corrupt (cut short)");
      input = {buffer.data(), static_cast<std::size_t>(n), 0};
      return true;
    }
  }

  // One decoding step into `output`; false on damage.
  bool Step(ZSTD_outBuffer* output) {
    if (input.pos == input.size && !Refill()) return false;
    const std::size_t r = ZSTD_decompressStream(context, output, &input);
    if (ZSTD_isError(r)) return Fail(std::string("corrupt (zstd: ") + ZSTD_getErrorName(r) + ")");
    frame_done = r == 0;
    return true;
  }
};

CheckedFileReader::CheckedFileReader(const fs::path& path) : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (s.fd < 0) {
    s.Fail(errno == ENOENT ? "missing" : std::string("cannot open: ") + std::strerror(errno));
    return;
  }
  s.context = ZSTD_createDCtx();
  if (!s.Refill()) return;
  const unsigned long long content = ZSTD_getFrameContentSize(s.input.src, s.input.size);
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN) {
    s.Fail("corrupt (not a zstd frame with its size)");
    return;
  }
  s.remaining = content;
}

CheckedFileReader::~CheckedFileReader() = default;

bool CheckedFileReader::ok() const { return state_->why.empty(); }
const std::string& CheckedFileReader::why() const { return state_->why; }
std::uint64_t CheckedFileReader::remaining() const { return state_->remaining; }

bool CheckedFileReader::Read(void* out, std::size_t size) {
  State& s = *state_;
  if (!ok()) return false;
  if (size > s.remaining) return s.Fail("corrupt (the content ends before its last field)");
  ZSTD_outBuffer output{out, size, 0};
  while (output.pos < output.size) {
    if (s.frame_done) return s.Fail("corrupt (the content ends early)");
    if (!s.Step(&output)) return false;
  }
  s.remaining -= size;
  return true;
}

bool CheckedFileReader::AtEnd() {
  State& s = *state_;
  if (!ok()) return false;
  if (s.remaining != 0) return s.Fail("corrupt (bytes after the last field)");
  // Feed the decoder until it has read the checksum (it answers 0).
  char extra = 0;
  while (!s.frame_done) {
    ZSTD_outBuffer output{&extra, 1, 0};
    if (!s.Step(&output)) return false;
    if (output.pos > 0) return s.Fail("corrupt (more content than its size)");
  }
  if (s.input.pos != s.input.size || ::read(s.fd, &extra, 1) != 0)
    return s.Fail("corrupt (bytes after the frame)");
  return true;
}

}  // namespace scanimate
