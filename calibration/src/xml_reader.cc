#include "xml_reader.h"

#include "scanimate/core/error.h"

namespace scanimate::calibration::internal {
namespace {

constexpr int kMaxDepth = 64;

class Parser {
 public:
  Parser(const std::string& text, const std::string& file) : text_(text), file_(file) {}

  XmlElement Parse() {
    SkipMisc();
    if (AtEnd() || Peek() != '<') Fail("expected an XML element");
    XmlElement root = ReadElement(0);
    SkipMisc();
    if (!AtEnd()) Fail("content after the root element </" + root.name + ">");
    return root;
  }

 private:
  bool AtEnd() const { return pos_ >= text_.size(); }
  char Peek(std::size_t ahead = 0) const {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }
  bool StartsWith(const char* s) const {
    return text_.compare(pos_, std::char_traits<char>::length(s), s) == 0;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(file_ + ":" + std::to_string(line_) + ": " + what);
  }
  void Advance() {
    if (text_[pos_] == '\n') ++line_;
    ++pos_;
  }
  void SkipSpace() {
    while (!AtEnd() && (Peek() == ' ' || Peek() == '\t' || Peek() == '\n' || Peek() == '\r')) {
      Advance();
    }
  }
  void SkipUntil(const std::string& end, const std::string& what) {
    const std::size_t found = text_.find(end, pos_);
    if (found == std::string::npos) Fail("unterminated " + what);
    while (pos_ < found + end.size()) Advance();
  }
  // Whitespace, comments, processing instructions, a DOCTYPE.
  void SkipMisc() {
    while (true) {
      SkipSpace();
      if (StartsWith("<?")) {
        SkipUntil("?>", "<?...?>");
      } else if (StartsWith("<!--")) {
        SkipUntil("-->", "comment");
      } else if (StartsWith("<!")) {
        SkipUntil(">", "<!...>");
      } else {
        return;
      }
    }
  }
  static bool IsNameChar(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.' || c == ':';
  }
  std::string ReadName() {
    std::string name;
    while (!AtEnd() && IsNameChar(Peek())) name += text_[pos_++];
    if (name.empty()) {
      Fail(AtEnd() ? std::string("unexpected end of file in a tag")
                   : std::string("expected a name, got '") + Peek() + "'");
    }
    return name;
  }
  std::string Decode(const std::string& raw) const {
    std::string out;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      const std::size_t semicolon = raw.find(';', i);
      const std::string entity =
          semicolon == std::string::npos ? raw.substr(i) : raw.substr(i, semicolon - i + 1);
      if (entity == "&amp;") {
        out += '&';
      } else if (entity == "&lt;") {
        out += '<';
      } else if (entity == "&gt;") {
        out += '>';
      } else if (entity == "&quot;") {
        out += '"';
      } else if (entity == "&apos;") {
        out += '\'';
      } else {
        Fail("unsupported entity '" + entity + "' in an attribute");
      }
      i = semicolon;
    }
    return out;
  }
  XmlElement ReadElement(int depth) {
    if (depth > kMaxDepth) Fail("elements nested too deeply");
    XmlElement element;
    element.line = line_;
    Advance();  // '<'
    element.name = ReadName();
    while (true) {
      SkipSpace();
      if (AtEnd()) Fail("unterminated tag <" + element.name + ">");
      if (Peek() == '/' && Peek(1) == '>') {
        pos_ += 2;
        return element;
      }
      if (Peek() == '>') {
        ++pos_;
        break;
      }
      const std::string attribute = ReadName();
      SkipSpace();
      if (Peek() != '=') Fail("expected '=' after the attribute '" + attribute + "'");
      ++pos_;
      SkipSpace();
      const char quote = Peek();
      if (quote != '"' && quote != '\'') Fail("expected a quoted value for '" + attribute + "'");
      ++pos_;
      const std::size_t end = text_.find(quote, pos_);
      if (end == std::string::npos) Fail("unterminated value of '" + attribute + "'");
      std::string raw = text_.substr(pos_, end - pos_);
      if (raw.find('<') != std::string::npos) Fail("'<' in the value of '" + attribute + "'");
      while (pos_ < end) Advance();
      ++pos_;
      if (!element.attributes.emplace(attribute, Decode(raw)).second) {
        Fail("attribute '" + attribute + "' twice in <" + element.name + ">");
      }
    }
    // Content: children, text (skipped), comments, until the end tag.
    while (true) {
      while (!AtEnd() && Peek() != '<') Advance();
      if (AtEnd()) {
        line_ = element.line;
        Fail("<" + element.name + "> is never closed");
      }
      if (StartsWith("<!--")) {
        SkipUntil("-->", "comment");
      } else if (StartsWith("<![CDATA[")) {
        SkipUntil("]]>", "CDATA section");
      } else if (StartsWith("<?")) {
        SkipUntil("?>", "<?...?>");
      } else if (StartsWith("</")) {
        pos_ += 2;
        const std::string name = ReadName();
        SkipSpace();
        if (Peek() != '>') Fail("expected '>' to end </" + name);
        ++pos_;
        if (name != element.name) {
          Fail("</" + name + "> closes <" + element.name + "> (opened on line " +
               std::to_string(element.line) + ")");
        }
        return element;
      } else {
        element.children.push_back(ReadElement(depth + 1));
      }
    }
  }

  const std::string& text_;
  const std::string& file_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

std::vector<const XmlElement*> XmlElement::Children(const std::string& child_name) const {
  std::vector<const XmlElement*> out;
  for (const XmlElement& child : children) {
    if (child.name == child_name) out.push_back(&child);
  }
  return out;
}

XmlElement ParseXml(const std::string& text, const std::string& file) {
  if (text.find('\0') != std::string::npos) throw InputError(file + ": holds NUL bytes: not XML");
  return Parser(text, file).Parse();
}

}  // namespace scanimate::calibration::internal
