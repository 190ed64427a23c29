#include "scanimate/retarget/correspondences.h"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"

namespace scanimate::retarget {
namespace {

// Version 1: pairs only; version 2 adds "fixed_components". Both are read;
// version 1 is written when nothing is fixed.
constexpr int kOldestVersion = 1;
constexpr int kFormatVersion = 2;

// An error lists this many problems, then says how many more there are.
constexpr std::size_t kProblemsListed = 10;

// A pair in the file takes at least ~25 bytes; names make it longer. A file
// far larger than kMaxPairs of them is refused before it is parsed (100 MB
// once took 18 s and 2.3 GB to reach the first error).
constexpr std::uintmax_t kMaxFileBytes = 400ull * CorrespondencePair::kMaxPairs;

int ReadIndex(const nlohmann::json& pair, const char* key, const std::string& where) {
  if (!pair.contains(key)) throw InputError(where + ": missing key \"" + key + "\"");
  const auto& value = pair.at(key);
  if (!value.is_number_integer()) {
    throw InputError(where + ": \"" + key + "\" must be an integer triangle index, got " +
                     value.dump());
  }
  const auto index = value.get<long long>();
  if (index < 0 || index > std::numeric_limits<int>::max()) {
    throw InputError(where + ": \"" + key + "\" = " + std::to_string(index) +
                     " is not a valid triangle index");
  }
  return static_cast<int>(index);
}

std::string PairName(std::size_t k, const CorrespondencePair& pair) {
  std::string name = "pair " + std::to_string(k);
  if (!pair.name.empty()) name += " (\"" + pair.name + "\")";
  return name;
}

std::string FixedName(std::size_t k, const FixedComponent& fixed) {
  std::string name = "fixed_components[" + std::to_string(k) + "]";
  if (!fixed.name.empty()) name += " (\"" + fixed.name + "\")";
  return name;
}

// The optional "name" of an entry; appended to `where` so that every later
// message about the entry names it.
std::string ReadName(const nlohmann::json& entry, std::string* where) {
  if (!entry.contains("name")) return "";
  if (!entry["name"].is_string()) throw InputError(*where + ": \"name\" must be a string");
  std::string name = entry["name"].get<std::string>();
  *where += " (\"" + name + "\")";
  return name;
}

}  // namespace

Correspondences ReadCorrespondences(const std::filesystem::path& path) {
  const std::string file = path.string();
  if (std::filesystem::is_directory(path)) throw InputError(file + ": is a folder, not a file");
  std::ifstream in(path);
  if (!in) throw InputError(file + ": cannot open correspondences file");
  std::error_code size_error;
  const std::uintmax_t bytes = std::filesystem::file_size(path, size_error);
  if (!size_error && bytes > kMaxFileBytes) {
    throw InputError(
        file + ": " + std::to_string(bytes / (1024 * 1024)) + " MB is far more than " +
        std::to_string(CorrespondencePair::kMaxPairs) + " marker pairs take (at most " +
        std::to_string(kMaxFileBytes / (1024 * 1024)) + " MB): not a correspondences file?");
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseCorrespondences(text, file);
}

Correspondences ParseCorrespondences(std::string_view text, const std::string& file) {
  if (text.size() > kMaxFileBytes) {
    throw InputError(file + ": " + std::to_string(text.size() / (1024 * 1024)) +
                     " MB is far more than " + std::to_string(CorrespondencePair::kMaxPairs) +
                     " marker pairs take: not correspondences?");
  }
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the offset of the error; name the line too.
    const std::size_t upto = std::min<std::size_t>(e.byte, text.size());
    const long line = 1 + std::count(text.begin(), text.begin() + upto, '\n');
    throw InputError(file + ": line " + std::to_string(line) + ": invalid JSON (" + e.what() + ")");
  } catch (const nlohmann::json::exception& e) {  // a number out of range ("1e400")
    throw InputError(file + ": invalid JSON (" + e.what() + ")");
  }
  if (!root.is_object()) throw InputError(file + ": top level must be a JSON object");
  if (!root.contains("version")) throw InputError(file + ": missing key \"version\"");
  const auto& version_value = root["version"];
  const long long version =
      version_value.is_number_integer() ? version_value.get<long long>() : kOldestVersion - 1;
  if (version < kOldestVersion || version > kFormatVersion) {
    throw InputError(file + ": unsupported \"version\" " + version_value.dump() +
                     " (this build reads versions " + std::to_string(kOldestVersion) + " and " +
                     std::to_string(kFormatVersion) + ")");
  }
  if (!root.contains("pairs") || !root["pairs"].is_array()) {
    throw InputError(file + ": missing array \"pairs\"");
  }
  Correspondences result;
  result.source = file;
  const auto& pairs = root["pairs"];
  if (pairs.size() > CorrespondencePair::kMaxPairs) {
    throw InputError(file + ": " + std::to_string(pairs.size()) + " pairs, more than the " +
                     std::to_string(CorrespondencePair::kMaxPairs) + " markers allowed");
  }
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    std::string where = file + ": pairs[" + std::to_string(k) + "]";
    const auto& entry = pairs[k];
    if (!entry.is_object()) throw InputError(where + ": must be an object");
    CorrespondencePair pair;
    // The name first, so that every later message about this pair names it.
    pair.name = ReadName(entry, &where);
    pair.template_triangle = ReadIndex(entry, "template", where);
    pair.target_triangle = ReadIndex(entry, "target", where);
    result.pairs.push_back(std::move(pair));
  }
  if (!root.contains("fixed_components")) return result;
  if (version < 2) {
    throw InputError(file + ": \"fixed_components\" needs \"version\": 2 (this file says " +
                     version_value.dump() + ")");
  }
  const auto& fixed = root["fixed_components"];
  if (!fixed.is_array()) throw InputError(file + ": \"fixed_components\" must be an array");
  if (fixed.size() > FixedComponent::kMaxFixedComponents) {
    throw InputError(file + ": " + std::to_string(fixed.size()) +
                     " fixed components, more than the " +
                     std::to_string(FixedComponent::kMaxFixedComponents) + " allowed");
  }
  for (std::size_t k = 0; k < fixed.size(); ++k) {
    std::string where = file + ": fixed_components[" + std::to_string(k) + "]";
    const auto& entry = fixed[k];
    if (!entry.is_object()) throw InputError(where + ": must be an object");
    FixedComponent component;
    component.name = ReadName(entry, &where);
    component.target_triangle = ReadIndex(entry, "triangle", where);
    result.fixed_components.push_back(std::move(component));
  }
  return result;
}

std::string CorrespondencesJson(const Correspondences& c) {
  nlohmann::json root;
  root["version"] = c.fixed_components.empty() ? kOldestVersion : kFormatVersion;
  root["pairs"] = nlohmann::json::array();
  for (const auto& pair : c.pairs) {
    nlohmann::json entry{{"template", pair.template_triangle}, {"target", pair.target_triangle}};
    if (!pair.name.empty()) entry["name"] = pair.name;
    root["pairs"].push_back(entry);
  }
  if (!c.fixed_components.empty()) {
    root["fixed_components"] = nlohmann::json::array();
    for (const auto& fixed : c.fixed_components) {
      nlohmann::json entry{{"triangle", fixed.target_triangle}};
      if (!fixed.name.empty()) entry["name"] = fixed.name;
      root["fixed_components"].push_back(entry);
    }
  }
  return root.dump(1) + "\n";
}

void WriteCorrespondences(const std::filesystem::path& path, const Correspondences& c) {
  const auto temporary = std::filesystem::path(path.string() + ".tmp");
  {
    std::ofstream out(temporary);
    out << CorrespondencesJson(c);
    if (!out) throw InputError(path.string() + ": cannot write correspondences");
  }
  std::filesystem::rename(temporary, path);
}

void ValidateCorrespondences(const Correspondences& c, const Mesh& template_reference,
                             const Mesh& target, const std::string& source) {
  const auto num_template = template_reference.F.rows();
  const auto num_target = target.F.rows();
  // Not the correspondences' fault: say so instead of a problem per pair.
  if (num_target == 0) throw InputError(source + ": the target mesh has no triangles");
  if (num_template == 0) throw InputError(source + ": the template mesh has no triangles");
  std::vector<std::string> problems;
  if (c.pairs.empty()) problems.push_back("no pairs: at least one marker is needed");
  int out_of_range = 0;
  std::map<int, std::size_t> template_seen, target_seen;
  for (std::size_t k = 0; k < c.pairs.size(); ++k) {
    const auto& pair = c.pairs[k];
    const std::string name = PairName(k, pair);
    if (pair.template_triangle < 0 || pair.template_triangle >= num_template) {
      problems.push_back(name + ": template triangle " + std::to_string(pair.template_triangle) +
                         " out of range (template has " + std::to_string(num_template) +
                         " triangles)");
      ++out_of_range;
    } else if (auto [it, fresh] = template_seen.emplace(pair.template_triangle, k); !fresh) {
      problems.push_back(name + ": template triangle " + std::to_string(pair.template_triangle) +
                         " already used by pair " + std::to_string(it->second));
    }
    if (pair.target_triangle < 0 || pair.target_triangle >= num_target) {
      problems.push_back(name + ": target triangle " + std::to_string(pair.target_triangle) +
                         " out of range (target has " + std::to_string(num_target) + " triangles)");
      ++out_of_range;
    } else if (auto [it, fresh] = target_seen.emplace(pair.target_triangle, k); !fresh) {
      problems.push_back(name + ": target triangle " + std::to_string(pair.target_triangle) +
                         " already used by pair " + std::to_string(it->second));
    }
  }
  const MeshReport report = CheckMesh(target);
  const MeshReport template_report = CheckMesh(template_reference);
  std::vector<char> degenerate(num_target, 0), template_degenerate(num_template, 0);
  for (int t : report.degenerate_triangles) degenerate[t] = 1;
  for (int t : template_report.degenerate_triangles) template_degenerate[t] = 1;
  // Per component: the first pair marking it, or -1.
  std::vector<long> component_marker(report.num_components, -1);
  for (std::size_t k = 0; k < c.pairs.size(); ++k) {
    const auto& pair = c.pairs[k];
    if (pair.target_triangle >= 0 && pair.target_triangle < num_target) {
      long& marker = component_marker[report.vertex_component[target.F(pair.target_triangle, 0)]];
      if (marker < 0) marker = static_cast<long>(k);
      if (degenerate[pair.target_triangle]) {
        problems.push_back(PairName(k, pair) + ": target triangle " +
                           std::to_string(pair.target_triangle) + " is degenerate (zero area)");
      }
    }
    if (pair.template_triangle >= 0 && pair.template_triangle < num_template &&
        template_degenerate[pair.template_triangle]) {
      problems.push_back(PairName(k, pair) + ": template triangle " +
                         std::to_string(pair.template_triangle) +
                         " is degenerate (zero area): it has no rotation");
    }
  }
  // Components made of unreferenced vertices carry no surface and need no marker.
  std::vector<char> component_has_triangles(report.num_components, 0);
  std::vector<int> component_example(report.num_components, -1);
  for (int t = 0; t < num_target; ++t) {
    const int comp = report.vertex_component[target.F(t, 0)];
    component_has_triangles[comp] = 1;
    if (component_example[comp] < 0) component_example[comp] = t;
  }
  // Fixed components: each named once, by a triangle in range, and not marked.
  std::vector<long> component_fixed(report.num_components, -1);
  for (std::size_t k = 0; k < c.fixed_components.size(); ++k) {
    const int t = c.fixed_components[k].target_triangle;
    const std::string name = FixedName(k, c.fixed_components[k]);
    if (t < 0 || t >= num_target) {
      problems.push_back(name + ": target triangle " + std::to_string(t) +
                         " out of range (target has " + std::to_string(num_target) + " triangles)");
      ++out_of_range;
      continue;
    }
    const int comp = report.vertex_component[target.F(t, 0)];
    const std::string component = "target component " + std::to_string(comp) +
                                  " (containing triangle " + std::to_string(t) + ")";
    if (component_fixed[comp] >= 0) {
      problems.push_back(name + ": " + component + " is already fixed by fixed_components[" +
                         std::to_string(component_fixed[comp]) + "]");
      continue;
    }
    component_fixed[comp] = static_cast<long>(k);
    if (component_marker[comp] >= 0) {
      const auto marker = static_cast<std::size_t>(component_marker[comp]);
      problems.push_back(name + ": " + component + " also has a marker (" +
                         PairName(marker, c.pairs[marker]) +
                         "): a component is either fixed or moved by its markers");
    }
  }
  int surface_components = 0, unmarked_components = 0;
  for (int comp = 0; comp < report.num_components; ++comp) {
    surface_components += component_has_triangles[comp];
    if (component_has_triangles[comp] && component_marker[comp] < 0 && component_fixed[comp] < 0 &&
        c.pairs.size() > 0) {
      ++unmarked_components;
      problems.push_back("target component " + std::to_string(comp) + " (containing triangle " +
                         std::to_string(component_example[comp]) +
                         ") has no marker: every connected component needs at least one, or an "
                         "entry in \"fixed_components\" to keep it at rest");
    }
  }
  if (!problems.empty()) {
    // The likely cause first when the problems are many of one kind.
    std::string cause;
    if (unmarked_components > static_cast<int>(kProblemsListed)) {
      cause = "the target has " + std::to_string(surface_components) + " components, " +
              std::to_string(unmarked_components) +
              " without a marker: unwelded (duplicate vertices at shared corners)?";
    } else if (out_of_range > static_cast<int>(kProblemsListed)) {
      cause =
          std::to_string(out_of_range) + " indices out of range: correspondences for another mesh?";
    }
    std::ostringstream message;
    message << source << ": " << problems.size() << " problem" << (problems.size() > 1 ? "s" : "")
            << ": ";
    if (!cause.empty()) message << cause << "; ";
    const std::size_t listed = std::min(problems.size(), kProblemsListed);
    for (std::size_t k = 0; k < listed; ++k) message << (k ? "; " : "") << problems[k];
    if (problems.size() > listed) message << "; and " << problems.size() - listed << " more";
    throw InputError(message.str());
  }
}

}  // namespace scanimate::retarget
