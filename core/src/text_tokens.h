#pragma once
// The one tokenizer of core's text formats (OBJ, ASCII PLY): lines,
// whitespace-separated tokens, and numbers parsed whole and correctly
// rounded (std::from_chars).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace scanimate::internal {

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits text into lines. A line ends at '\n' (a '\r' before it dropped) and,
// with `lone_cr_ends_line`, also at a '\r' not followed by '\n' (old Mac
// files, which OBJ readers accept).
class LineReader {
 public:
  LineReader(std::string_view text, bool lone_cr_ends_line)
      : text_(text), lone_cr_ends_line_(lone_cr_ends_line) {}

  bool Next(std::string_view* line);
  // 1-based number of the line last returned.
  std::size_t line_number() const { return line_number_; }
  // Offset just past the line last returned.
  std::size_t position() const { return position_; }

 private:
  std::string_view text_;
  bool lone_cr_ends_line_;
  std::size_t position_ = 0;
  std::size_t line_number_ = 0;
};

// Whitespace-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line) {}
  bool Next(std::string_view* token);
  // The rest of the line without surrounding blanks.
  std::string_view Rest() const;
  std::size_t CountRemaining() const;

 private:
  std::string_view line_;
  std::size_t position_ = 0;
};

// The whole token must be a number (a leading '+' is allowed).
bool ParseDouble(std::string_view token, double* value);
bool ParseInteger(std::string_view token, std::int64_t* value);

// A token quoted for a message, shortened when long.
std::string Quote(std::string_view token);

}  // namespace scanimate::internal
