#pragma once
// A file of bytes that reads back whole and unchanged or not at all: what a
// cache keeps (retarget's set-up cache, docs/retarget.md). The bytes are one
// zstd frame with its content size and checksum, written to a temporary file
// and renamed into place, so a killed writer leaves the old file or none and
// a truncated or flipped file is refused, never read as wrong data.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace scanimate {

// Throws InputError naming `path` when it cannot be written.
void WriteCheckedFile(const std::filesystem::path& path, std::string_view bytes);

// Reads a checked file's content in pieces straight into the caller's
// buffers (a cache of tens of megabytes is read without a copy of it):
//
//   CheckedFileReader in(path);
//   if (in.ok() && in.Read(&header, sizeof header) && ... && in.AtEnd()) use it;
//   else log in.why();
//
// Nothing read may be trusted before AtEnd() confirmed the checksum.
class CheckedFileReader {
 public:
  explicit CheckedFileReader(const std::filesystem::path& path);
  ~CheckedFileReader();
  CheckedFileReader(const CheckedFileReader&) = delete;
  CheckedFileReader& operator=(const CheckedFileReader&) = delete;

  // False once anything failed; why() then says what ("missing",
  // "corrupt (...)", "cut short", a read error).
  bool ok() const;
  const std::string& why() const;
  // Content bytes not read yet (from the frame's header).
  std::uint64_t remaining() const;
  // Exactly `size` bytes of the content into `out`.
  bool Read(void* out, std::size_t size);
  // Whether the content ends here with its checksum right.
  bool AtEnd();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace scanimate
