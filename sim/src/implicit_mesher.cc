#include "implicit_mesher.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace scanimate::sim::internal {
namespace {

constexpr int kBlock = 8;  // grid points per block side

// The six tetrahedra of a cube: paths from corner 0 to corner 7 along the
// axes in each order. Corner c has offset (c & 1, c >> 1 & 1, c >> 2 & 1).
constexpr std::array<std::array<int, 4>, 6> kTets = {{
    {0, 1, 3, 7},  // x, y, z
    {0, 1, 5, 7},  // x, z, y
    {0, 2, 3, 7},  // y, x, z
    {0, 2, 6, 7},  // y, z, x
    {0, 4, 5, 7},  // z, x, y
    {0, 4, 6, 7},  // z, y, x
}};

struct Grid {
  int nx = 0, ny = 0, nz = 0;
  Eigen::Vector3d origin;
  double h = 0;
  std::vector<float> values;  // nx * ny * nz, x fastest

  std::int64_t Index(int i, int j, int k) const {
    return i + static_cast<std::int64_t>(nx) * (j + static_cast<std::int64_t>(ny) * k);
  }
  Eigen::Vector3d Point(std::int64_t g) const {
    const std::int64_t i = g % nx;
    const std::int64_t j = (g / nx) % ny;
    const std::int64_t k = g / (static_cast<std::int64_t>(nx) * ny);
    return origin + h * Eigen::Vector3d(double(i), double(j), double(k));
  }
};

Grid SampleGrid(const ImplicitField& field, const MesherOptions& options) {
  if (!(options.spacing > 0))
    throw std::invalid_argument("PolygoniseImplicit: spacing must be > 0");
  Grid grid;
  grid.h = options.spacing;
  // One spare layer outside the box on every side, so the border is outside.
  grid.origin = options.box_min - Eigen::Vector3d::Constant(grid.h);
  const Eigen::Vector3d extent = options.box_max - options.box_min;
  grid.nx = static_cast<int>(std::ceil(extent.x() / grid.h)) + 3;
  grid.ny = static_cast<int>(std::ceil(extent.y() / grid.h)) + 3;
  grid.nz = static_cast<int>(std::ceil(extent.z() / grid.h)) + 3;
  grid.values.assign(static_cast<std::size_t>(grid.nx) * grid.ny * grid.nz, 1.0f);

  std::vector<Eigen::Vector3d> points;
  std::vector<float> values;
  for (int bk = 0; bk < grid.nz; bk += kBlock) {
    for (int bj = 0; bj < grid.ny; bj += kBlock) {
      for (int bi = 0; bi < grid.nx; bi += kBlock) {
        const int ei = std::min(bi + kBlock, grid.nx), ej = std::min(bj + kBlock, grid.ny),
                  ek = std::min(bk + kBlock, grid.nz);
        const Eigen::Vector3d lo = grid.origin + grid.h * Eigen::Vector3d(bi, bj, bk);
        const Eigen::Vector3d hi = grid.origin + grid.h * Eigen::Vector3d(ei - 1, ej - 1, ek - 1);
        const Eigen::Vector3d centre = 0.5 * (lo + hi);
        const double radius = 0.5 * (hi - lo).norm();
        points.clear();
        for (int k = bk; k < ek; ++k)
          for (int j = bj; j < ej; ++j)
            for (int i = bi; i < ei; ++i)
              points.push_back(grid.origin + grid.h * Eigen::Vector3d(i, j, k));
        float constant = 1.0f;
        const bool evaluated = field.EvaluateBlock(centre, radius, points, &values, &constant);
        std::size_t n = 0;
        for (int k = bk; k < ek; ++k)
          for (int j = bj; j < ej; ++j)
            for (int i = bi; i < ei; ++i, ++n) {
              const bool border = i == 0 || j == 0 || k == 0 || i == grid.nx - 1 ||
                                  j == grid.ny - 1 || k == grid.nz - 1;
              float value = evaluated ? values[n] : constant;
              if (border) value = std::max(value, 1e-6f);
              grid.values[grid.Index(i, j, k)] = value;
            }
      }
    }
  }
  return grid;
}

// Calls emit(tet_corner_grid_indices, inside_mask) for every tetrahedron
// the surface crosses.
template <typename Emit>
void ForEachCrossedTet(const Grid& grid, Emit&& emit) {
  const std::int64_t sx = 1, sy = grid.nx, sz = static_cast<std::int64_t>(grid.nx) * grid.ny;
  const std::array<std::int64_t, 8> corner_offset = {
      0, sx, sy, sx + sy, sz, sx + sz, sy + sz, sx + sy + sz,
  };
  for (int k = 0; k + 1 < grid.nz; ++k) {
    for (int j = 0; j + 1 < grid.ny; ++j) {
      for (int i = 0; i + 1 < grid.nx; ++i) {
        const std::int64_t base = grid.Index(i, j, k);
        int mask = 0;
        for (int c = 0; c < 8; ++c) {
          if (grid.values[base + corner_offset[c]] < 0.0f) mask |= 1 << c;
        }
        if (mask == 0 || mask == 0xff) continue;
        for (const auto& tet : kTets) {
          int inside = 0;
          std::array<std::int64_t, 4> g;
          for (int t = 0; t < 4; ++t) {
            g[t] = base + corner_offset[tet[t]];
            if (mask & (1 << tet[t])) inside |= 1 << t;
          }
          if (inside == 0 || inside == 0xf) continue;
          emit(g, inside);
        }
      }
    }
  }
}

int PopCount4(int mask) { return (mask & 1) + (mask >> 1 & 1) + (mask >> 2 & 1) + (mask >> 3 & 1); }

Mesh MarchTetrahedra(const Grid& grid) {
  Mesh mesh;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::unordered_map<std::uint64_t, int> edge_vertex;
  edge_vertex.reserve(1 << 16);
  const std::uint64_t n = grid.values.size();

  auto vertex_on_edge = [&](std::int64_t a, std::int64_t b) {
    const std::uint64_t lo = std::min(a, b), hi = std::max(a, b);
    const std::uint64_t key = lo * n + hi;
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<int>(vertices.size()));
    if (inserted) {
      const double fa = grid.values[a], fb = grid.values[b];
      // a and b have opposite signs; keep the vertex off the grid points so
      // that no triangle collapses.
      const double t = std::clamp(fa / (fa - fb), 0.02, 0.98);
      vertices.push_back((1.0 - t) * grid.Point(a) + t * grid.Point(b));
    }
    return it->second;
  };

  ForEachCrossedTet(grid, [&](const std::array<std::int64_t, 4>& g, int inside) {
    std::array<int, 4> in{}, out{};
    int num_in = 0, num_out = 0;
    Eigen::Vector3d c_in = Eigen::Vector3d::Zero(), c_out = Eigen::Vector3d::Zero();
    for (int t = 0; t < 4; ++t) {
      if (inside & (1 << t)) {
        in[num_in++] = t;
        c_in += grid.Point(g[t]);
      } else {
        out[num_out++] = t;
        c_out += grid.Point(g[t]);
      }
    }
    const Eigen::Vector3d outward = c_out / num_out - c_in / num_in;
    auto add = [&](int a, int b, int c) {
      const Eigen::Vector3d normal = (vertices[b] - vertices[a]).cross(vertices[c] - vertices[a]);
      if (normal.dot(outward) >= 0) {
        triangles.emplace_back(a, b, c);
      } else {
        triangles.emplace_back(a, c, b);
      }
    };
    if (num_in == 1 || num_out == 1) {
      // One corner apart: a triangle on its three edges.
      const bool lone_inside = num_in == 1;
      const int apex = lone_inside ? in[0] : out[0];
      const auto& others = lone_inside ? out : in;
      const int p = vertex_on_edge(g[apex], g[others[0]]);
      const int q = vertex_on_edge(g[apex], g[others[1]]);
      const int r = vertex_on_edge(g[apex], g[others[2]]);
      add(p, q, r);
    } else {
      // Two and two: a quad on the four mixed edges, cycle ac, ad, bd, bc,
      // split along its shorter diagonal.
      const int ac = vertex_on_edge(g[in[0]], g[out[0]]);
      const int ad = vertex_on_edge(g[in[0]], g[out[1]]);
      const int bd = vertex_on_edge(g[in[1]], g[out[1]]);
      const int bc = vertex_on_edge(g[in[1]], g[out[0]]);
      if ((vertices[ac] - vertices[bd]).squaredNorm() <=
          (vertices[ad] - vertices[bc]).squaredNorm()) {
        add(ac, ad, bd);
        add(ac, bd, bc);
      } else {
        add(ad, bd, bc);
        add(ad, bc, ac);
      }
    }
  });

  mesh.V.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t v = 0; v < vertices.size(); ++v) mesh.V.row(v) = vertices[v].transpose();
  mesh.F.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t f = 0; f < triangles.size(); ++f) mesh.F.row(f) = triangles[f].transpose();
  return mesh;
}

int FindRoot(std::vector<int>& parent, int v) {
  while (parent[v] != v) {
    parent[v] = parent[parent[v]];
    v = parent[v];
  }
  return v;
}

Mesh LargestComponent(const Mesh& mesh) {
  const int num_vertices = static_cast<int>(mesh.V.rows());
  std::vector<int> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int a = FindRoot(parent, mesh.F(f, 0));
    for (int k = 1; k < 3; ++k) {
      const int b = FindRoot(parent, mesh.F(f, k));
      if (a != b) parent[b] = a;
    }
  }
  std::vector<int> faces_per_root(num_vertices, 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) ++faces_per_root[FindRoot(parent, mesh.F(f, 0))];
  const int best = static_cast<int>(std::max_element(faces_per_root.begin(), faces_per_root.end()) -
                                    faces_per_root.begin());
  if (faces_per_root.empty() || faces_per_root[best] == mesh.F.rows()) return mesh;
  std::vector<int> new_index(num_vertices, -1);
  int kept = 0;
  for (int v = 0; v < num_vertices; ++v) {
    if (FindRoot(parent, v) == best) new_index[v] = kept++;
  }
  Mesh out;
  out.V.resize(kept, 3);
  for (int v = 0; v < num_vertices; ++v) {
    if (new_index[v] >= 0) out.V.row(new_index[v]) = mesh.V.row(v);
  }
  out.F.resize(faces_per_root[best], 3);
  Eigen::Index row = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    if (FindRoot(parent, mesh.F(f, 0)) != best) continue;
    for (int k = 0; k < 3; ++k) out.F(row, k) = new_index[mesh.F(f, k)];
    ++row;
  }
  return out;
}

// Jacobi steps moving each vertex toward its neighbours' centroid within its
// tangent plane: evens out the marching-tetrahedra triangles without
// shrinking the surface.
void RelaxTangentially(Mesh* mesh, int iterations, double step) {
  const int num_vertices = static_cast<int>(mesh->V.rows());
  const VertexAdjacency adjacency = BuildVertexAdjacency(num_vertices, mesh->F);
  Vertices normals(num_vertices, 3);
  Vertices next(num_vertices, 3);
  for (int iteration = 0; iteration < iterations; ++iteration) {
    normals.setZero();
    for (Eigen::Index f = 0; f < mesh->F.rows(); ++f) {
      const Eigen::RowVector3d a = mesh->V.row(mesh->F(f, 0)), b = mesh->V.row(mesh->F(f, 1)),
                               c = mesh->V.row(mesh->F(f, 2));
      const Eigen::RowVector3d n = (b - a).cross(c - a);
      for (int k = 0; k < 3; ++k) normals.row(mesh->F(f, k)) += n;
    }
    for (int v = 0; v < num_vertices; ++v) {
      const int begin = adjacency.offsets[v], end = adjacency.offsets[v + 1];
      Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
      for (int e = begin; e < end; ++e) centroid += mesh->V.row(adjacency.adjacency[e]);
      centroid /= std::max(1, end - begin);
      Eigen::RowVector3d d = centroid - mesh->V.row(v);
      const double length = normals.row(v).norm();
      if (length > 0) {
        const Eigen::RowVector3d n = normals.row(v) / length;
        d -= d.dot(n) * n;
      }
      next.row(v) = mesh->V.row(v) + step * d;
    }
    mesh->V.swap(next);
  }
}

}  // namespace

VertexAdjacency BuildVertexAdjacency(int num_vertices, const Triangles& F) {
  std::vector<std::uint64_t> edges;
  edges.reserve(static_cast<std::size_t>(F.rows()) * 6);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = static_cast<std::uint32_t>(F(f, k));
      const std::uint64_t b = static_cast<std::uint32_t>(F(f, (k + 1) % 3));
      edges.push_back(a << 32 | b);
      edges.push_back(b << 32 | a);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  VertexAdjacency adjacency;
  adjacency.offsets.assign(num_vertices + 1, 0);
  adjacency.adjacency.resize(edges.size());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    ++adjacency.offsets[(edges[e] >> 32) + 1];
    adjacency.adjacency[e] = static_cast<int>(edges[e] & 0xffffffffu);
  }
  for (int v = 0; v < num_vertices; ++v) adjacency.offsets[v + 1] += adjacency.offsets[v];
  return adjacency;
}

Mesh PolygoniseImplicit(const ImplicitField& field, const MesherOptions& options) {
  const Grid grid = SampleGrid(field, options);
  Mesh mesh = LargestComponent(MarchTetrahedra(grid));
  RelaxTangentially(&mesh, options.relax_iterations, options.relax_step);
  return mesh;
}

long CountImplicitTriangles(const ImplicitField& field, const MesherOptions& options) {
  const Grid grid = SampleGrid(field, options);
  long count = 0;
  ForEachCrossedTet(grid, [&](const std::array<std::int64_t, 4>&, int inside) {
    count += PopCount4(inside) == 2 ? 2 : 1;
  });
  return count;
}

}  // namespace scanimate::sim::internal
