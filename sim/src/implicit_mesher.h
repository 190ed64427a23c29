#pragma once
// Internal to sim: polygonisation of an implicit surface by marching
// tetrahedra on a regular grid (each cube split into six tetrahedra around
// its main diagonal, the same way in every cube, so the tetrahedra conform
// and the zero set is a closed 2-manifold by construction), followed by
// tangential relaxation of the vertices.
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "scanimate/core/mesh.h"

namespace scanimate::sim::internal {

// A scalar field, negative inside, roughly a signed distance (Lipschitz
// constant about 1).
class ImplicitField {
 public:
  virtual ~ImplicitField() = default;

  // Fills values[i] with the field at points[i] for points that all lie in
  // the ball (centre, radius). May instead prove that the field has one sign
  // in the whole ball: then it returns false and sets *constant to a value
  // of that sign (values untouched).
  virtual bool EvaluateBlock(const Eigen::Vector3d& centre, double radius,
                             const std::vector<Eigen::Vector3d>& points, std::vector<float>* values,
                             float* constant) const = 0;
};

struct MesherOptions {
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero();  // the field is positive on and
  Eigen::Vector3d box_max = Eigen::Vector3d::Ones();  // outside this box
  double spacing = 0.01;                              // grid step (metres)
  int relax_iterations = 6;                           // tangential smoothing steps
  double relax_step = 0.5;                            // fraction of the Laplacian step
};

// The zero set, counter-clockwise seen from outside (the positive side),
// reduced to its largest connected component.
Mesh PolygoniseImplicit(const ImplicitField& field, const MesherOptions& options);

// Only the number of triangles PolygoniseImplicit would make (before
// dropping small components): for choosing the spacing.
long CountImplicitTriangles(const ImplicitField& field, const MesherOptions& options);

// Vertex neighbours through edges, as compressed rows: neighbours of v are
// adjacency[offsets[v] .. offsets[v+1]).
struct VertexAdjacency {
  std::vector<int> offsets;
  std::vector<int> adjacency;
};
VertexAdjacency BuildVertexAdjacency(int num_vertices, const Triangles& F);

}  // namespace scanimate::sim::internal
