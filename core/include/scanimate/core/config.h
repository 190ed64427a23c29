#pragma once
// Reading YAML configs (acquire.yaml, session.yaml, ...) so that every
// mistake is one InputError line "FILE:LINE: KEY: what", where LINE is the
// line of the value at fault and KEY its path ("cameras[2].uri"):
//
//   const ConfigNode root = LoadConfig("acquire.yaml");
//   root.CheckKeys({"host", "cameras"});
//   const std::string host = root.String("host", "capture");
//   for (std::size_t i = 0; i < root["cameras"].size(); ++i) {
//     const ConfigNode camera = root["cameras"][i];
//     const double rate = camera.Number("frame_rate", 25, /*min=*/0.1, /*max=*/1000);
//   }
//
// Loading refuses what the YAML parser lets through: a key repeated in one
// map (the parser keeps the first silently) and a quoted value that never
// closes (the parser swallows the rest of the file into it). Numbers must be
// finite and in range ("1e400", ".nan" are refused with what they are).
#include <cstddef>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace YAML {
class Node;
}

namespace scanimate {

namespace internal {
struct ConfigSource;
}

class ConfigNode {
 public:
  // A node that is not in the file (a missing key): defined() is false,
  // line() is its parent's.
  bool defined() const;
  bool IsMap() const;
  bool IsSequence() const;
  const std::string& path() const { return path_; }  // "" for the top level
  int line() const { return line_; }                 // 1-based
  const std::filesystem::path& file() const;

  bool Has(const std::string& key) const;
  ConfigNode operator[](const std::string& key) const;  // a map's value
  ConfigNode operator[](std::size_t index) const;       // a sequence's element
  std::size_t size() const;                             // elements or keys

  // Throws unless this is a map whose keys are all in `known` (a typo is
  // an error, not a default): "unknown key (expected one of: a, b)".
  void CheckKeys(const std::set<std::string>& known) const;

  // This node's value. Each throws InputError naming path() and line().
  std::string AsString() const;
  double AsNumber(double min, double max) const;  // finite, in [min, max]
  long long AsInteger(long long min, long long max) const;
  bool AsBool() const;
  std::filesystem::path AsPath() const;  // relative paths: from the file's folder
  std::vector<std::string> AsStrings() const;
  std::map<std::string, std::string> AsStringMap() const;

  // A key's value, or `fallback` when the key is absent.
  std::string String(const std::string& key, const std::string& fallback) const;
  double Number(const std::string& key, double fallback, double min, double max) const;
  std::optional<double> OptionalNumber(const std::string& key, double min, double max) const;
  long long Integer(const std::string& key, long long fallback, long long min, long long max) const;
  bool Bool(const std::string& key, bool fallback) const;
  std::filesystem::path Path(const std::string& key) const;  // empty when absent
  // A key that must be there ("KEY: missing" on the map's line otherwise).
  ConfigNode Required(const std::string& key) const;

  // "FILE:LINE: PATH: what" (PATH left out at the top level).
  [[noreturn]] void Fail(const std::string& what) const;
  // The same for a key of this map, present or not.
  [[noreturn]] void FailKey(const std::string& key, const std::string& what) const;

 private:
  friend ConfigNode LoadConfig(const std::filesystem::path& file);
  friend ConfigNode ParseConfig(std::string_view text, const std::filesystem::path& name);
  ConfigNode(std::shared_ptr<const internal::ConfigSource> source,
             std::shared_ptr<const YAML::Node> node, std::string path, int line);
  std::string ScalarText() const;
  std::string ChildPath(const std::string& key) const;

  std::shared_ptr<const internal::ConfigSource> source_;
  std::shared_ptr<const YAML::Node> node_;  // null when not defined
  std::string path_;
  int line_ = 1;
};

// A value from a fixed list of names: "'x' is not one of a, b" otherwise.
template <typename Enum>
Enum ParseChoice(const ConfigNode& node, const std::vector<std::pair<std::string, Enum>>& choices) {
  const std::string text = node.AsString();
  std::string names;
  for (const auto& [name, value] : choices) {
    if (name == text) return value;
    names += (names.empty() ? "" : ", ") + name;
  }
  node.Fail("'" + text + "' is not one of " + names);
}

// Loads a YAML config. Throws InputError "FILE: missing or unreadable",
// "FILE:LINE: <the parser's message>", a repeated key or an unterminated
// quote, each with its line.
ConfigNode LoadConfig(const std::filesystem::path& file);
// The same for text in memory; `name` stands for the file in messages.
ConfigNode ParseConfig(std::string_view text, const std::filesystem::path& name);

}  // namespace scanimate
