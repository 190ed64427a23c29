// Wavefront OBJ: vertices (v), faces (f, polygons fan-triangulated in file
// order) and groups (o, g). Everything else (normals, texture coordinates,
// materials) is read past. One pass over the lines parses and checks; every
// error names the line.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mesh_io_internal.h"
#include "text_tokens.h"

namespace scanimate::internal {
namespace {

namespace fs = std::filesystem;

struct ObjContent {
  std::vector<double> coordinates;                   // 3 per vertex
  std::vector<int> face_indices;                     // 0-based, face_sizes[f] per face
  std::vector<unsigned char> face_sizes;             // per face
  std::vector<std::size_t> face_line;                // per face
  std::vector<std::int64_t> face_written;            // per face index: as written, for messages
  std::vector<int> face_group_set;                   // per face: index into group_sets, -1 if none
  std::vector<std::vector<std::string>> group_sets;  // names in force (o and g)
  std::vector<std::string> group_names;              // unique, in order of first appearance
};

ObjContent ScanObj(const fs::path& path, std::string_view text) {
  ObjContent obj;
  std::set<std::string> seen_names;
  std::string object;
  std::vector<std::string> groups;
  auto open_group_set = [&]() {
    std::vector<std::string> names;
    if (!object.empty()) names.push_back(object);
    names.insert(names.end(), groups.begin(), groups.end());
    for (const std::string& name : names) {
      if (seen_names.insert(name).second) obj.group_names.push_back(name);
    }
    obj.group_sets.push_back(std::move(names));
  };

  LineReader lines(text, /*lone_cr_ends_line=*/true);
  std::string_view line;
  while (lines.Next(&line)) {
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.Next(&keyword) || keyword[0] == '#') continue;
    const std::size_t line_number = lines.line_number();
    if (keyword == "v") {
      const std::size_t vertex = obj.coordinates.size() / 3 + 1;
      for (int k = 0; k < 3; ++k) {
        std::string_view token;
        if (!tokens.Next(&token)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + " has " + std::to_string(k) +
                       " coordinates, 3 needed");
        }
        double value;
        if (!ParseDouble(token, &value)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + ": coordinate " + Quote(token) +
                       " is not a number");
        }
        if (!std::isfinite(value)) {
          FailLine(path, line_number,
                   "vertex " + std::to_string(vertex) + ": coordinate " + Quote(token) +
                       " is not finite");
        }
        obj.coordinates.push_back(value);
      }
    } else if (keyword == "f") {
      const std::size_t face = obj.face_line.size() + 1;
      const std::int64_t vertices_so_far = static_cast<std::int64_t>(obj.coordinates.size() / 3);
      std::size_t count = 0;
      std::string_view token;
      while (tokens.Next(&token)) {
        const std::string_view index = token.substr(0, token.find('/'));
        std::int64_t value;
        if (!ParseInteger(index, &value)) {
          FailLine(path, line_number,
                   "face " + std::to_string(face) + ": vertex index " + Quote(index) +
                       " is not an integer");
        }
        if (value == 0) {
          FailLine(path, line_number,
                   "face " + std::to_string(face) + ": vertex index 0 (OBJ counts from 1)");
        }
        // Positive indices count from the file's first vertex (checked
        // against all vertices once read), negative ones back from the last
        // vertex before this line.
        const std::int64_t resolved = value > 0 ? value - 1 : vertices_so_far + value;
        if (resolved < 0 || resolved >= std::numeric_limits<int>::max()) {
          FailLine(path, line_number,
                   "face " + std::to_string(face) + ": vertex index " + std::to_string(value) +
                       " out of range (" + std::to_string(vertices_so_far) +
                       " vertices precede it)");
        }
        ++count;
        if (count > std::numeric_limits<unsigned char>::max()) {
          FailLine(
              path, line_number,
              "face " + std::to_string(face) + " has more than 255 vertices (the most supported)");
        }
        obj.face_indices.push_back(static_cast<int>(resolved));
        obj.face_written.push_back(value);
      }
      if (count < 3) {
        FailLine(path, line_number,
                 "face " + std::to_string(face) + " has " + std::to_string(count) +
                     " vertices, at least 3 needed");
      }
      obj.face_sizes.push_back(static_cast<unsigned char>(count));
      obj.face_line.push_back(line_number);
      obj.face_group_set.push_back(static_cast<int>(obj.group_sets.size()) - 1);
    } else if (keyword == "o") {
      object = std::string(tokens.Rest());
      groups.clear();
      open_group_set();
    } else if (keyword == "g") {
      groups.clear();
      std::string_view name;
      while (tokens.Next(&name)) groups.emplace_back(name);
      open_group_set();
    }
  }
  return obj;
}

// Which group sets hold `group`; throws listing the groups when none does.
std::vector<char> SelectGroupSets(const fs::path& path, const ObjContent& obj,
                                  const std::string* group) {
  std::vector<char> selected(obj.group_sets.size(), group == nullptr);
  if (group == nullptr) return selected;
  if (std::find(obj.group_names.begin(), obj.group_names.end(), *group) == obj.group_names.end()) {
    if (obj.group_names.empty()) Fail(path, "no group '" + *group + "': the file has none");
    constexpr std::size_t kMaxListed = 20;
    std::string available;
    for (std::size_t i = 0; i < std::min(kMaxListed, obj.group_names.size()); ++i) {
      available += (i > 0 ? ", " : "") + obj.group_names[i];
    }
    if (obj.group_names.size() > kMaxListed) {
      available += ", ... (" + std::to_string(obj.group_names.size() - kMaxListed) + " more)";
    }
    Fail(path, "no group '" + *group + "'; available: " + available);
  }
  for (std::size_t s = 0; s < obj.group_sets.size(); ++s) {
    const auto& names = obj.group_sets[s];
    selected[s] = std::find(names.begin(), names.end(), *group) != names.end();
  }
  return selected;
}

}  // namespace

Mesh ParseObj(const fs::path& path, std::string_view text, const std::string* group) {
  const ObjContent obj = ScanObj(path, text);
  const std::vector<char> set_selected = SelectGroupSets(path, obj, group);
  const std::size_t num_vertices = obj.coordinates.size() / 3;

  std::vector<int> triangles;
  std::size_t offset = 0;
  for (std::size_t face = 0; face < obj.face_sizes.size(); ++face) {
    const std::size_t count = obj.face_sizes[face];
    for (std::size_t k = offset; k < offset + count; ++k) {
      if (static_cast<std::size_t>(obj.face_indices[k]) >= num_vertices) {
        FailLine(path, obj.face_line[face],
                 "face " + std::to_string(face + 1) + ": vertex index " +
                     std::to_string(obj.face_written[k]) + " out of range (the file has " +
                     std::to_string(num_vertices) + " vertices)");
      }
    }
    const int set = obj.face_group_set[face];
    if (group == nullptr || (set >= 0 && set_selected[set])) {
      AppendFan(obj.face_indices.data() + offset, count, &triangles);
    }
    offset += count;
  }

  Mesh mesh;
  if (group == nullptr) {
    mesh.V.resize(static_cast<Eigen::Index>(num_vertices), 3);
    std::copy(obj.coordinates.begin(), obj.coordinates.end(), mesh.V.data());
    mesh.F = ToTriangles(triangles);
    return mesh;
  }
  // Compact to the referenced vertices, keeping their relative order.
  std::vector<int> new_index(num_vertices, -1);
  for (const int v : triangles) new_index[v] = 0;
  int kept = 0;
  for (int& index : new_index) {
    if (index == 0) index = kept++;
  }
  mesh.V.resize(kept, 3);
  for (std::size_t v = 0; v < num_vertices; ++v) {
    if (new_index[v] < 0) continue;
    for (int k = 0; k < 3; ++k) mesh.V(new_index[v], k) = obj.coordinates[3 * v + k];
  }
  for (int& v : triangles) v = new_index[v];
  mesh.F = ToTriangles(triangles);
  return mesh;
}

std::string ObjText(const Mesh& mesh) {
  std::string out = "# scanimate: " + std::to_string(mesh.V.rows()) + " vertices, " +
                    std::to_string(mesh.F.rows()) + " triangles\n";
  out.reserve(out.size() + 64 * mesh.V.rows() + 24 * mesh.F.rows());
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    AppendFormatted(&out, "v %.17g %.17g %.17g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    AppendFormatted(&out, "f %ld %ld %ld\n", mesh.F(f, 0) + 1L, mesh.F(f, 1) + 1L,
                    mesh.F(f, 2) + 1L);
  }
  return out;
}

}  // namespace scanimate::internal
