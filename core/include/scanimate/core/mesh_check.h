#pragma once
// Structural checks of a triangle mesh: what a real scan gets wrong.
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate {

struct MeshReport {
  std::vector<int> degenerate_triangles;   // zero (or below tolerance) area
  std::vector<int> unreferenced_vertices;  // in no triangle
  // Undirected edges (a < b) shared by more than two triangles.
  std::vector<std::pair<int, int>> non_manifold_edges;
  // Per vertex: index of its connected component (through triangles);
  // unreferenced vertices get a component of their own.
  std::vector<int> vertex_component;
  int num_components = 0;
  double bounding_box_diagonal = 0;

  bool HasProblems() const {
    return !degenerate_triangles.empty() || !unreferenced_vertices.empty() ||
           !non_manifold_edges.empty();
  }
  // One line per problem class, naming the first few offending indices;
  // empty when there is none.
  std::string Summary() const;
};

// `relative_area_tolerance`: a triangle is degenerate when its area is at most
// this times the squared bounding-box diagonal.
MeshReport CheckMesh(const Mesh& mesh, double relative_area_tolerance = 1e-14);

}  // namespace scanimate
