#include "scanimate/core/config.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "scanimate/core/error.h"

namespace scanimate {
namespace fs = std::filesystem;

namespace internal {
struct ConfigSource {
  fs::path file;
  std::string text;
};
}  // namespace internal

namespace {

using internal::ConfigSource;

int LineOf(const YAML::Node& node, int fallback) {
  return node.IsDefined() && node.Mark().line >= 0 ? node.Mark().line + 1 : fallback;
}

[[noreturn]] void FailAt(const ConfigSource& source, int line, const std::string& path,
                         const std::string& what) {
  throw InputError(source.file.string() + ":" + std::to_string(line) + ": " +
                   (path.empty() ? "" : path + ": ") + what);
}

// True when the quoted scalar starting at `pos` closes before the end of the
// text. yaml-cpp takes an unclosed quote to run to the end of the file.
bool QuoteCloses(const std::string& text, std::size_t pos) {
  const char quote = text[pos];
  for (std::size_t i = pos + 1; i < text.size(); ++i) {
    if (quote == '"' && text[i] == '\\') {
      ++i;
    } else if (text[i] == quote) {
      if (quote == '\'' && i + 1 < text.size() && text[i + 1] == '\'') {
        ++i;  // '' is an escaped quote inside single quotes
        continue;
      }
      return true;
    }
  }
  return false;
}

std::string KeyPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

// Refuses repeated keys and unclosed quotes anywhere in the tree.
void CheckTree(const ConfigSource& source, const YAML::Node& node, const std::string& path) {
  if (node.IsScalar()) {
    const std::size_t pos = static_cast<std::size_t>(std::max(0, node.Mark().pos));
    if (node.Tag() == "!" && pos < source.text.size() &&
        (source.text[pos] == '"' || source.text[pos] == '\'') && !QuoteCloses(source.text, pos)) {
      FailAt(source, LineOf(node, 1), path,
             std::string("unterminated quote (") + source.text[pos] +
                 " never closes, so the rest of the file would be this value)");
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      CheckTree(source, node[i], path + "[" + std::to_string(i) + "]");
  } else if (node.IsMap()) {
    std::map<std::string, int> seen;  // key -> line
    for (const auto& entry : node) {
      const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : "?";
      const int line = LineOf(entry.first, 1);
      const auto [it, inserted] = seen.emplace(key, line);
      if (!inserted) {
        FailAt(source, line, KeyPath(path, key),
               "appears twice in one map (first on line " + std::to_string(it->second) + ")");
      }
      CheckTree(source, entry.first, KeyPath(path, key));
      CheckTree(source, entry.second, KeyPath(path, key));
    }
  }
}

}  // namespace

ConfigNode::ConfigNode(std::shared_ptr<const ConfigSource> source,
                       std::shared_ptr<const YAML::Node> node, std::string path, int line)
    : source_(std::move(source)), node_(std::move(node)), path_(std::move(path)), line_(line) {}

bool ConfigNode::defined() const { return node_ != nullptr; }
bool ConfigNode::IsMap() const { return node_ && node_->IsMap(); }
bool ConfigNode::IsSequence() const { return node_ && node_->IsSequence(); }
const fs::path& ConfigNode::file() const { return source_->file; }

std::string ConfigNode::ChildPath(const std::string& key) const { return KeyPath(path_, key); }

bool ConfigNode::Has(const std::string& key) const {
  return IsMap() && static_cast<bool>((*node_)[key]);
}

ConfigNode ConfigNode::operator[](const std::string& key) const {
  if (!Has(key)) return ConfigNode(source_, nullptr, ChildPath(key), line_);
  const YAML::Node child = (*node_)[key];
  return ConfigNode(source_, std::make_shared<const YAML::Node>(child), ChildPath(key),
                    LineOf(child, line_));
}

ConfigNode ConfigNode::operator[](std::size_t index) const {
  const std::string path = path_ + "[" + std::to_string(index) + "]";
  if (!IsSequence() || index >= node_->size()) return ConfigNode(source_, nullptr, path, line_);
  const YAML::Node child = (*node_)[index];
  return ConfigNode(source_, std::make_shared<const YAML::Node>(child), path, LineOf(child, line_));
}

std::size_t ConfigNode::size() const { return node_ ? node_->size() : 0; }

void ConfigNode::Fail(const std::string& what) const { FailAt(*source_, line_, path_, what); }

void ConfigNode::FailKey(const std::string& key, const std::string& what) const {
  (*this)[key].Fail(what);
}

void ConfigNode::CheckKeys(const std::set<std::string>& known) const {
  if (!IsMap()) Fail("expected a map of keys");
  for (const auto& entry : *node_) {
    const std::string key = entry.first.Scalar();
    if (known.count(key)) continue;
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    FailAt(*source_, LineOf(entry.first, line_), ChildPath(key),
           "unknown key (expected one of: " + list + ")");
  }
}

std::string ConfigNode::ScalarText() const {
  if (!node_) Fail("missing");
  if (!node_->IsScalar()) Fail("expected a single value, not a list or map");
  return node_->Scalar();
}

std::string ConfigNode::AsString() const { return ScalarText(); }

double ConfigNode::AsNumber(double min, double max) const {
  const std::string text = ScalarText();
  std::string_view digits = text;
  if (digits.starts_with('+')) digits.remove_prefix(1);
  // YAML's spellings of NaN and infinity (from_chars takes "nan" and "inf").
  for (const char* name :
       {".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "-.inf", "-.Inf", "-.INF"}) {
    if (digits == name) Fail("'" + text + "' is not a finite number");
  }
  double value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec == std::errc::result_out_of_range)
    Fail("'" + text + "' is out of range (beyond what a double holds)");
  if (ec != std::errc() || end != digits.data() + digits.size())
    Fail("'" + text + "' is not a number");
  if (!std::isfinite(value)) Fail("'" + text + "' is not a finite number");
  if (value < min || value > max) {
    std::ostringstream range;
    range << "must be in [" << min << ", " << max << "], not " << text;
    Fail(range.str());
  }
  return value;
}

long long ConfigNode::AsInteger(long long min, long long max) const {
  const std::string text = ScalarText();
  std::string_view digits = text;
  if (digits.starts_with('+')) digits.remove_prefix(1);
  long long value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec == std::errc::result_out_of_range) Fail("'" + text + "' is out of range");
  if (ec != std::errc() || end != digits.data() + digits.size())
    Fail("'" + text + "' is not an integer");
  if (value < min || value > max)
    Fail("must be in " + std::to_string(min) + ".." + std::to_string(max) + ", not " + text);
  return value;
}

bool ConfigNode::AsBool() const {
  const std::string text = ScalarText();
  bool value = false;
  if (!YAML::convert<bool>::decode(*node_, value)) Fail("'" + text + "' is not true or false");
  return value;
}

fs::path ConfigNode::AsPath() const {
  const fs::path path(AsString());
  if (path.empty() || path.is_absolute()) return path;
  return source_->file.parent_path() / path;
}

std::vector<std::string> ConfigNode::AsStrings() const {
  if (!IsSequence()) Fail(node_ ? "expected a list" : "missing");
  std::vector<std::string> values;
  for (std::size_t i = 0; i < size(); ++i) values.push_back((*this)[i].AsString());
  return values;
}

std::map<std::string, std::string> ConfigNode::AsStringMap() const {
  if (!IsMap()) Fail(node_ ? "expected a map" : "missing");
  std::map<std::string, std::string> values;
  for (const auto& entry : *node_)
    values[entry.first.Scalar()] = (*this)[entry.first.Scalar()].AsString();
  return values;
}

std::string ConfigNode::String(const std::string& key, const std::string& fallback) const {
  return Has(key) ? (*this)[key].AsString() : fallback;
}

double ConfigNode::Number(const std::string& key, double fallback, double min, double max) const {
  return Has(key) ? (*this)[key].AsNumber(min, max) : fallback;
}

std::optional<double> ConfigNode::OptionalNumber(const std::string& key, double min,
                                                 double max) const {
  if (!Has(key)) return std::nullopt;
  return (*this)[key].AsNumber(min, max);
}

long long ConfigNode::Integer(const std::string& key, long long fallback, long long min,
                              long long max) const {
  return Has(key) ? (*this)[key].AsInteger(min, max) : fallback;
}

bool ConfigNode::Bool(const std::string& key, bool fallback) const {
  return Has(key) ? (*this)[key].AsBool() : fallback;
}

fs::path ConfigNode::Path(const std::string& key) const {
  return Has(key) ? (*this)[key].AsPath() : fs::path();
}

ConfigNode ConfigNode::Required(const std::string& key) const {
  if (!Has(key)) FailKey(key, "missing");
  return (*this)[key];
}

namespace {

std::shared_ptr<const YAML::Node> ParseTree(const ConfigSource& source) {
  YAML::Node root;
  try {
    root = YAML::Load(source.text);
  } catch (const YAML::Exception& e) {
    FailAt(source, e.mark.line + 1, "", e.msg);
  }
  CheckTree(source, root, "");
  return std::make_shared<const YAML::Node>(root);
}

}  // namespace

ConfigNode LoadConfig(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::error_code ec;
  if (!in || fs::is_directory(file, ec))
    throw InputError(file.string() + ": missing or unreadable");
  std::ostringstream text;
  text << in.rdbuf();
  auto source = std::make_shared<ConfigSource>();
  source->file = file;
  source->text = text.str();
  auto root = ParseTree(*source);
  return ConfigNode(std::move(source), root, "", LineOf(*root, 1));
}

ConfigNode ParseConfig(std::string_view text, const fs::path& name) {
  auto source = std::make_shared<ConfigSource>();
  source->file = name;
  source->text = std::string(text);
  auto root = ParseTree(*source);
  return ConfigNode(std::move(source), root, "", LineOf(*root, 1));
}

}  // namespace scanimate
