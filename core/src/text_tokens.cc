#include "text_tokens.h"

#include <charconv>
#include <system_error>

namespace scanimate::internal {
namespace {

std::string_view StripPlus(std::string_view token) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
    token.remove_prefix(1);
  }
  return token;
}

template <typename T>
bool ParseWhole(std::string_view token, T* value) {
  token = StripPlus(token);
  const char* end = token.data() + token.size();
  const auto [stop, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && stop == end;
}

}  // namespace

bool LineReader::Next(std::string_view* line) {
  if (position_ >= text_.size()) return false;
  std::size_t end = position_;
  std::size_t next = text_.size();
  for (; end < text_.size(); ++end) {
    if (text_[end] == '\n') {
      next = end + 1;
      break;
    }
    if (text_[end] == '\r') {
      if (end + 1 < text_.size() && text_[end + 1] == '\n') {
        next = end + 2;
        break;
      }
      if (lone_cr_ends_line_) {
        next = end + 1;
        break;
      }
    }
  }
  *line = text_.substr(position_, end - position_);
  if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
  position_ = next;
  ++line_number_;
  return true;
}

bool Tokens::Next(std::string_view* token) {
  while (position_ < line_.size() && IsBlank(line_[position_])) ++position_;
  if (position_ >= line_.size()) return false;
  const std::size_t start = position_;
  while (position_ < line_.size() && !IsBlank(line_[position_])) ++position_;
  *token = line_.substr(start, position_ - start);
  return true;
}

std::string_view Tokens::Rest() const {
  std::size_t start = position_;
  std::size_t end = line_.size();
  while (start < end && IsBlank(line_[start])) ++start;
  while (end > start && IsBlank(line_[end - 1])) --end;
  return line_.substr(start, end - start);
}

std::size_t Tokens::CountRemaining() const {
  Tokens copy = *this;
  std::size_t count = 0;
  std::string_view ignored;
  while (copy.Next(&ignored)) ++count;
  return count;
}

bool ParseDouble(std::string_view token, double* value) { return ParseWhole(token, value); }

bool ParseInteger(std::string_view token, std::int64_t* value) { return ParseWhole(token, value); }

std::string Quote(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on "'" + ...
  std::string quoted = "'";
  quoted.append(token.substr(0, kMaxShown));
  quoted.append(token.size() > kMaxShown ? "...'" : "'");
  return quoted;
}

}  // namespace scanimate::internal
