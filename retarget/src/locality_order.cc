#include "locality_order.h"

#include <algorithm>
#include <numeric>

namespace scanimate::retarget::internal {

LocalityOrder OrderForLocality(const Mesh& mesh) {
  const int n = static_cast<int>(mesh.V.rows());
  const int num_triangles = static_cast<int>(mesh.F.rows());
  // Vertex adjacency (CSR) through triangle edges, neighbours by degree.
  std::vector<int> offsets(n + 1, 0);
  for (int t = 0; t < num_triangles; ++t)
    for (int k = 0; k < 3; ++k) offsets[mesh.F(t, k) + 1] += 2;
  for (int v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
  std::vector<int> neighbours(offsets[n]);
  {
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (int t = 0; t < num_triangles; ++t) {
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.F(t, k);
        neighbours[fill[v]++] = mesh.F(t, (k + 1) % 3);
        neighbours[fill[v]++] = mesh.F(t, (k + 2) % 3);
      }
    }
  }

  LocalityOrder order;
  order.vertex_source.reserve(n);
  std::vector<int> new_index(n, -1);
  std::vector<int> unreferenced;
  for (int start = 0; start < n; ++start) {
    if (new_index[start] >= 0) continue;
    if (offsets[start] == offsets[start + 1]) {
      unreferenced.push_back(start);
      continue;
    }
    // Breadth-first from the first unvisited vertex of the component.
    size_t head = order.vertex_source.size();
    new_index[start] = static_cast<int>(head);
    order.vertex_source.push_back(start);
    for (; head < order.vertex_source.size(); ++head) {
      const int v = order.vertex_source[head];
      for (int e = offsets[v]; e < offsets[v + 1]; ++e) {
        const int w = neighbours[e];
        if (new_index[w] < 0) {
          new_index[w] = static_cast<int>(order.vertex_source.size());
          order.vertex_source.push_back(w);
        }
      }
    }
  }
  for (int v : unreferenced) {
    new_index[v] = static_cast<int>(order.vertex_source.size());
    order.vertex_source.push_back(v);
  }

  order.mesh.V.resize(n, 3);
  for (int i = 0; i < n; ++i) order.mesh.V.row(i) = mesh.V.row(order.vertex_source[i]);
  Triangles renumbered(num_triangles, 3);
  for (int t = 0; t < num_triangles; ++t)
    for (int k = 0; k < 3; ++k) renumbered(t, k) = new_index[mesh.F(t, k)];
  std::vector<int> triangle_source(num_triangles);
  std::iota(triangle_source.begin(), triangle_source.end(), 0);
  std::stable_sort(triangle_source.begin(), triangle_source.end(), [&](int a, int b) {
    return renumbered.row(a).minCoeff() < renumbered.row(b).minCoeff();
  });
  order.mesh.F.resize(num_triangles, 3);
  order.triangle_index.resize(num_triangles);
  for (int t = 0; t < num_triangles; ++t) {
    order.mesh.F.row(t) = renumbered.row(triangle_source[t]);
    order.triangle_index[triangle_source[t]] = t;
  }
  return order;
}

}  // namespace scanimate::retarget::internal
