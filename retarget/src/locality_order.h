#pragma once
// Renumbering of a mesh for memory locality: the per-frame passes gather
// over each vertex's triangles and each triangle's vertices, which is fast
// only when neighbours are near in memory. Real scans (and subdivided meshes)
// number their vertices with no such care.
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::retarget::internal {

struct LocalityOrder {
  Mesh mesh;                        // renumbered
  std::vector<int> vertex_source;   // new vertex i is original vertex vertex_source[i]
  std::vector<int> triangle_index;  // original triangle t is new triangle triangle_index[t]
};

// Vertices in breadth-first (Cuthill-McKee) order per connected component,
// unreferenced ones last; triangles sorted by their smallest new vertex index.
LocalityOrder OrderForLocality(const Mesh& mesh);

}  // namespace scanimate::retarget::internal
