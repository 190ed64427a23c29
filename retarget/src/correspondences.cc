#include "scanimate/retarget/correspondences.h"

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

constexpr int kFormatVersion = 1;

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

}  // namespace

Correspondences ReadCorrespondences(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw InputError(file + ": cannot open correspondences file");
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the offset of the error; name the line too.
    in.clear();
    in.seekg(0);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t upto = std::min<std::size_t>(e.byte, text.size());
    const long line = 1 + std::count(text.begin(), text.begin() + upto, '\n');
    throw InputError(file + ": line " + std::to_string(line) + ": invalid JSON (" + e.what() + ")");
  }
  if (!root.is_object()) throw InputError(file + ": top level must be a JSON object");
  if (!root.contains("version")) throw InputError(file + ": missing key \"version\"");
  if (!root["version"].is_number_integer() || root["version"].get<int>() != kFormatVersion) {
    throw InputError(file + ": unsupported \"version\" " + root["version"].dump() +
                     " (this build reads version " + std::to_string(kFormatVersion) + ")");
  }
  if (!root.contains("pairs") || !root["pairs"].is_array()) {
    throw InputError(file + ": missing array \"pairs\"");
  }
  Correspondences result;
  result.source = file;
  const auto& pairs = root["pairs"];
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::string where = file + ": pairs[" + std::to_string(k) + "]";
    const auto& entry = pairs[k];
    if (!entry.is_object()) throw InputError(where + ": must be an object");
    CorrespondencePair pair;
    pair.template_triangle = ReadIndex(entry, "template", where);
    pair.target_triangle = ReadIndex(entry, "target", where);
    if (entry.contains("name")) {
      if (!entry["name"].is_string()) throw InputError(where + ": \"name\" must be a string");
      pair.name = entry["name"].get<std::string>();
    }
    result.pairs.push_back(std::move(pair));
  }
  return result;
}

void WriteCorrespondences(const std::filesystem::path& path, const Correspondences& c) {
  nlohmann::json root;
  root["version"] = kFormatVersion;
  root["pairs"] = nlohmann::json::array();
  for (const auto& pair : c.pairs) {
    nlohmann::json entry{{"template", pair.template_triangle}, {"target", pair.target_triangle}};
    if (!pair.name.empty()) entry["name"] = pair.name;
    root["pairs"].push_back(entry);
  }
  const auto temporary = std::filesystem::path(path.string() + ".tmp");
  {
    std::ofstream out(temporary);
    out << root.dump(1) << "\n";
    if (!out) throw InputError(path.string() + ": cannot write correspondences");
  }
  std::filesystem::rename(temporary, path);
}

void ValidateCorrespondences(const Correspondences& c, const Mesh& template_reference,
                             const Mesh& target, const std::string& source) {
  std::vector<std::string> problems;
  const auto num_template = template_reference.F.rows();
  const auto num_target = target.F.rows();
  if (c.pairs.empty()) problems.push_back("no pairs: at least one marker is needed");
  std::map<int, std::size_t> template_seen, target_seen;
  for (std::size_t k = 0; k < c.pairs.size(); ++k) {
    const auto& pair = c.pairs[k];
    const std::string name = PairName(k, pair);
    if (pair.template_triangle < 0 || pair.template_triangle >= num_template) {
      problems.push_back(name + ": template triangle " + std::to_string(pair.template_triangle) +
                         " out of range (template has " + std::to_string(num_template) +
                         " triangles)");
    } else if (auto [it, fresh] = template_seen.emplace(pair.template_triangle, k); !fresh) {
      problems.push_back(name + ": template triangle " + std::to_string(pair.template_triangle) +
                         " already used by pair " + std::to_string(it->second));
    }
    if (pair.target_triangle < 0 || pair.target_triangle >= num_target) {
      problems.push_back(name + ": target triangle " + std::to_string(pair.target_triangle) +
                         " out of range (target has " + std::to_string(num_target) + " triangles)");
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
  std::vector<char> component_marked(report.num_components, 0);
  for (std::size_t k = 0; k < c.pairs.size(); ++k) {
    const auto& pair = c.pairs[k];
    if (pair.target_triangle >= 0 && pair.target_triangle < num_target) {
      component_marked[report.vertex_component[target.F(pair.target_triangle, 0)]] = 1;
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
  for (int comp = 0; comp < report.num_components; ++comp) {
    if (component_has_triangles[comp] && !component_marked[comp] && c.pairs.size() > 0) {
      problems.push_back("target component " + std::to_string(comp) + " (containing triangle " +
                         std::to_string(component_example[comp]) +
                         ") has no marker: every connected component needs at least one");
    }
  }
  if (!problems.empty()) {
    std::ostringstream message;
    message << source << ": " << problems.size() << " problem" << (problems.size() > 1 ? "s" : "")
            << ": ";
    for (std::size_t k = 0; k < problems.size(); ++k) message << (k ? "; " : "") << problems[k];
    throw InputError(message.str());
  }
}

namespace {

Correspondences NearestTriangles(const Mesh& template_reference, const Mesh& target,
                                 const std::vector<int>& template_triangles,
                                 const std::vector<int>* template_labels,
                                 const std::vector<int>* target_labels) {
  auto centroids = [](const Mesh& mesh) {
    Eigen::MatrixX3d c(mesh.F.rows(), 3);
    for (int t = 0; t < mesh.F.rows(); ++t) {
      c.row(t) =
          (mesh.V.row(mesh.F(t, 0)) + mesh.V.row(mesh.F(t, 1)) + mesh.V.row(mesh.F(t, 2))) / 3.0;
    }
    return c;
  };
  const Eigen::MatrixX3d target_centroids = centroids(target);
  const Eigen::RowVector3d template_min = template_reference.V.colwise().minCoeff();
  const Eigen::RowVector3d template_extent =
      template_reference.V.colwise().maxCoeff() - template_min;
  const Eigen::RowVector3d target_min = target.V.colwise().minCoeff();
  const Eigen::RowVector3d target_extent = target.V.colwise().maxCoeff() - target_min;
  Correspondences result;
  std::vector<char> used(target.F.rows(), 0);
  for (int t : template_triangles) {
    const auto& F = template_reference.F;
    const Eigen::RowVector3d c =
        (template_reference.V.row(F(t, 0)) + template_reference.V.row(F(t, 1)) +
         template_reference.V.row(F(t, 2))) /
        3.0;
    Eigen::RowVector3d mapped = target_min;
    for (int d = 0; d < 3; ++d) {
      const double u = template_extent[d] > 0 ? (c[d] - template_min[d]) / template_extent[d] : 0.5;
      mapped[d] += u * target_extent[d];
    }
    int best = -1;
    double best_distance = std::numeric_limits<double>::infinity();
    for (int g = 0; g < target_centroids.rows(); ++g) {
      if (used[g]) continue;
      if (template_labels && (*template_labels)[t] != (*target_labels)[g]) continue;
      const double distance = (target_centroids.row(g) - mapped).squaredNorm();
      if (distance < best_distance) best_distance = distance, best = g;
    }
    if (best < 0) continue;
    used[best] = 1;
    result.pairs.push_back({t, best, ""});
  }
  return result;
}

}  // namespace

Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles) {
  return NearestTriangles(template_reference, target, template_triangles, nullptr, nullptr);
}

Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles,
                                               const std::vector<int>& template_labels,
                                               const std::vector<int>& target_labels) {
  if (template_labels.size() != static_cast<std::size_t>(template_reference.F.rows()) ||
      target_labels.size() != static_cast<std::size_t>(target.F.rows())) {
    throw std::invalid_argument(
        "NearestTriangleCorrespondences: one label per triangle of each mesh");
  }
  return NearestTriangles(template_reference, target, template_triangles, &template_labels,
                          &target_labels);
}

}  // namespace scanimate::retarget
