#include "toml_reader.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>

#include "scanimate/core/error.h"

namespace scanimate::calibration::internal {
namespace {

constexpr int kMaxDepth = 16;  // nested arrays

class Parser {
 public:
  Parser(const std::string& text, const std::string& file) : text_(text), file_(file) {}

  TomlDocument Parse() {
    TomlDocument document;
    document.tables.emplace_back();
    document.tables.back().line = 1;
    std::set<std::string> table_names = {""};
    std::set<std::string> keys;
    while (true) {
      SkipBlankAndComments();
      if (AtEnd()) break;
      if (Peek() == '[') {
        const int header_line = line_;
        if (Peek(1) == '[') Fail("arrays of tables ([[...]]) are not supported");
        ++pos_;
        SkipSpaces();
        std::string name = ReadKey();
        SkipSpaces();
        while (Peek() == '.') {
          ++pos_;
          SkipSpaces();
          name += '.';
          name += ReadKey();
          SkipSpaces();
        }
        if (Peek() != ']') Fail("expected ']' to close the table header");
        ++pos_;
        EndOfLine();
        if (!table_names.insert(name).second) {
          line_ = header_line;
          Fail("table [" + name + "] appears twice");
        }
        document.tables.emplace_back();
        document.tables.back().name = name;
        document.tables.back().line = header_line;
        keys.clear();
        continue;
      }
      const int key_line = line_;
      const std::string key = ReadKey();
      SkipSpaces();
      if (Peek() == '.') Fail("dotted keys are not supported");
      if (Peek() != '=') Fail("expected '=' after the key '" + key + "'");
      ++pos_;
      SkipSpaces();
      TomlValue value = ReadValue(0);
      EndOfLine();
      if (!keys.insert(key).second) {
        line_ = key_line;
        Fail("key '" + key + "' appears twice in " + TableName(document.tables.back().name));
      }
      document.tables.back().entries.emplace_back(key, std::move(value));
    }
    return document;
  }

 private:
  static std::string TableName(const std::string& name) {
    return name.empty() ? std::string("the top level") : "[" + name + "]";
  }
  bool AtEnd() const { return pos_ >= text_.size(); }
  char Peek(std::size_t ahead = 0) const {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(file_ + ":" + std::to_string(line_) + ": " + what);
  }
  void SkipSpaces() {
    while (Peek() == ' ' || Peek() == '\t') ++pos_;
  }
  void SkipComment() {
    if (Peek() != '#') return;
    while (!AtEnd() && Peek() != '\n') ++pos_;
  }
  void Newline() {
    if (Peek() == '\r') ++pos_;
    if (Peek() != '\n') Fail("stray carriage return");
    ++pos_;
    ++line_;
  }
  // Blank lines, comments and newlines (between statements and in arrays).
  void SkipBlankAndComments() {
    while (true) {
      SkipSpaces();
      SkipComment();
      if (Peek() == '\n' || Peek() == '\r') {
        Newline();
        continue;
      }
      return;
    }
  }
  void EndOfLine() {
    SkipSpaces();
    SkipComment();
    if (AtEnd()) return;
    if (Peek() != '\n' && Peek() != '\r') {
      Fail(std::string("unexpected '") + Peek() + "' after the value (one key = value a line)");
    }
    Newline();
  }
  static bool IsBareKeyChar(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  }
  std::string ReadKey() {
    if (Peek() == '"' || Peek() == '\'') return ReadString();
    std::string key;
    while (IsBareKeyChar(Peek())) key += text_[pos_++];
    if (key.empty()) {
      if (AtEnd()) Fail("unexpected end of file, expected a key");
      Fail(std::string("expected a key, got '") + Peek() + "'");
    }
    return key;
  }
  std::string ReadString() {
    const char quote = text_[pos_++];
    if (Peek() == quote && Peek(1) == quote) Fail("multi-line strings are not supported");
    std::string out;
    while (true) {
      if (AtEnd() || Peek() == '\n' || Peek() == '\r') Fail("unterminated string");
      const char c = text_[pos_++];
      if (c == quote) return out;
      if (c == '\\' && quote == '"') {
        const char e = text_[pos_ < text_.size() ? pos_++ : pos_];
        switch (e) {
          case '"':
            out += '"';
            break;
          case '\\':
            out += '\\';
            break;
          case 'n':
            out += '\n';
            break;
          case 't':
            out += '\t';
            break;
          case 'r':
            out += '\r';
            break;
          case 'b':
            out += '\b';
            break;
          case 'f':
            out += '\f';
            break;
          default:
            Fail(std::string("unsupported escape '\\") + e + "' in a string");
        }
        continue;
      }
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t') Fail("control character in a string");
      out += c;
    }
  }
  TomlValue ReadValue(int depth) {
    TomlValue value;
    value.line = line_;
    const char c = Peek();
    if (c == '"' || c == '\'') {
      value.kind = TomlValue::Kind::kString;
      value.text = ReadString();
      return value;
    }
    if (c == '[') {
      if (depth >= kMaxDepth) Fail("arrays nested too deeply");
      ++pos_;
      value.kind = TomlValue::Kind::kArray;
      while (true) {
        SkipBlankAndComments();
        if (Peek() == ']') {
          ++pos_;
          return value;
        }
        if (AtEnd()) {
          line_ = value.line;
          Fail("unterminated array (no closing ']')");
        }
        value.items.push_back(ReadValue(depth + 1));
        SkipBlankAndComments();
        if (Peek() == ',') {
          ++pos_;
          continue;
        }
        if (Peek() == ']') continue;
        if (AtEnd()) {
          line_ = value.line;
          Fail("unterminated array (no closing ']')");
        }
        Fail(std::string("expected ',' or ']' in an array, got '") + Peek() + "'");
      }
    }
    if (c == '{') Fail("inline tables are not supported");
    std::string word;
    while (!AtEnd() && (IsBareKeyChar(Peek()) || Peek() == '.' || Peek() == '+')) {
      word += text_[pos_++];
    }
    if (word.empty()) {
      if (AtEnd() || c == '\n' || c == '\r') Fail("missing value after '='");
      Fail(std::string("unexpected '") + c + "' where a value should be");
    }
    if (word == "true" || word == "false") {
      value.kind = TomlValue::Kind::kBool;
      value.boolean = word == "true";
      return value;
    }
    value.kind = TomlValue::Kind::kNumber;
    value.text = word;
    std::string digits;
    for (std::size_t i = 0; i < word.size(); ++i) {
      if (word[i] != '_') {
        digits += word[i];
        continue;
      }
      const bool between_digits = i > 0 && i + 1 < word.size() &&
                                  std::isdigit(static_cast<unsigned char>(word[i - 1])) &&
                                  std::isdigit(static_cast<unsigned char>(word[i + 1]));
      if (!between_digits) Fail("'" + word + "' is not a number");
    }
    const std::string unsigned_part =
        !digits.empty() && (digits[0] == '+' || digits[0] == '-') ? digits.substr(1) : digits;
    if (unsigned_part == "inf" || unsigned_part == "nan") {
      Fail("'" + word + "' is not a finite number");
    }
    if (unsigned_part.rfind("0x", 0) == 0 || unsigned_part.rfind("0o", 0) == 0 ||
        unsigned_part.rfind("0b", 0) == 0) {
      Fail("'" + word + "': hexadecimal, octal and binary numbers are not supported");
    }
    const char* begin = digits.c_str();
    char* end = nullptr;
    value.number = std::strtod(begin, &end);
    if (end != begin + digits.size() || digits.empty() ||
        !std::isdigit(static_cast<unsigned char>(unsigned_part[0]))) {
      Fail("'" + word + "' is not a number, a string, a boolean or an array");
    }
    if (!std::isfinite(value.number)) Fail("'" + word + "' is out of range");
    return value;
  }

  const std::string& text_;
  const std::string& file_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

const TomlValue* TomlTable::Find(const std::string& key) const {
  for (const auto& [name, value] : entries) {
    if (name == key) return &value;
  }
  return nullptr;
}

TomlDocument ParseToml(const std::string& text, const std::string& file) {
  if (text.find('\0') != std::string::npos) {
    throw InputError(file + ": holds NUL bytes: not a TOML file");
  }
  return Parser(text, file).Parse();
}

}  // namespace scanimate::calibration::internal
