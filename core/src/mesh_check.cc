#include "scanimate/core/mesh_check.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

namespace scanimate {
namespace {

// How many offending indices a summary line names.
constexpr std::size_t kSummaryExamples = 5;

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int a) {
    while (parent_[a] != a) {
      parent_[a] = parent_[parent_[a]];  // path halving
      a = parent_[a];
    }
    return a;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

template <typename T, typename Format>
void AppendLine(std::ostringstream& out, const std::vector<T>& items, const char* singular,
                const char* plural, Format format) {
  if (items.empty()) return;
  if (out.tellp() > 0) out << '\n';
  out << items.size() << ' ' << (items.size() == 1 ? singular : plural) << " (first: ";
  for (std::size_t i = 0; i < std::min(items.size(), kSummaryExamples); ++i) {
    if (i > 0) out << ", ";
    format(out, items[i]);
  }
  if (items.size() > kSummaryExamples) out << ", ...";
  out << ')';
}

}  // namespace

std::string MeshReport::Summary() const {
  std::ostringstream out;
  const auto plain = [](std::ostringstream& o, int i) { o << i; };
  AppendLine(out, degenerate_triangles, "degenerate triangle", "degenerate triangles", plain);
  AppendLine(out, unreferenced_vertices, "unreferenced vertex", "unreferenced vertices", plain);
  AppendLine(
      out, non_manifold_edges, "non-manifold edge", "non-manifold edges",
      [](std::ostringstream& o, const std::pair<int, int>& e) { o << e.first << '-' << e.second; });
  return out.str();
}

MeshReport CheckMesh(const Mesh& mesh, double relative_area_tolerance) {
  const Vertices& V = mesh.V;
  const Triangles& F = mesh.F;
  const int num_vertices = static_cast<int>(V.rows());
  const int num_triangles = static_cast<int>(F.rows());
  for (int f = 0; f < num_triangles; ++f) {
    for (int k = 0; k < 3; ++k) {
      if (F(f, k) < 0 || F(f, k) >= num_vertices) {
        throw std::invalid_argument("CheckMesh: triangle " + std::to_string(f) +
                                    " references vertex " + std::to_string(F(f, k)) + " of " +
                                    std::to_string(num_vertices));
      }
    }
  }

  MeshReport report;
  report.bounding_box_diagonal = BoundingBoxDiagonal(V);
  const double min_area =
      relative_area_tolerance * report.bounding_box_diagonal * report.bounding_box_diagonal;

  std::vector<char> referenced(num_vertices, 0);
  std::vector<std::uint64_t> edges;
  edges.reserve(3 * static_cast<std::size_t>(num_triangles));
  UnionFind components(num_vertices);
  for (int f = 0; f < num_triangles; ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    referenced[a] = referenced[b] = referenced[c] = 1;
    components.Union(a, b);
    components.Union(a, c);
    if (a == b || b == c || a == c) {
      report.degenerate_triangles.push_back(f);
    } else {
      const double area = 0.5 * (V.row(b) - V.row(a)).cross(V.row(c) - V.row(a)).norm();
      if (area <= min_area) report.degenerate_triangles.push_back(f);
    }
    // Each distinct undirected edge of the triangle once.
    std::uint64_t keys[3];
    int num_keys = 0;
    for (const auto& [p, q] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      if (p == q) continue;
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(p, q)) << 32) |
                                static_cast<std::uint32_t>(std::max(p, q));
      if (std::find(keys, keys + num_keys, key) == keys + num_keys) keys[num_keys++] = key;
    }
    edges.insert(edges.end(), keys, keys + num_keys);
  }

  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i > 2) {
      report.non_manifold_edges.emplace_back(static_cast<int>(edges[i] >> 32),
                                             static_cast<int>(edges[i] & 0xffffffffu));
    }
    i = j;
  }

  // Components numbered in order of their first vertex.
  report.vertex_component.assign(num_vertices, -1);
  std::vector<int> root_component(num_vertices, -1);
  for (int v = 0; v < num_vertices; ++v) {
    if (!referenced[v]) report.unreferenced_vertices.push_back(v);
    const int root = components.Find(v);
    if (root_component[root] < 0) root_component[root] = report.num_components++;
    report.vertex_component[v] = root_component[root];
  }
  return report;
}

}  // namespace scanimate
