#pragma once
// Triangle meshes as plain arrays, in the libigl convention.
#include <Eigen/Core>

namespace scanimate {

// #V by 3 vertex positions, one row per vertex (row-major, so a vertex is
// three contiguous doubles: the layout of PC2 caches and wire payloads).
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
// #F by 3 0-based vertex indices, one row per triangle, counter-clockwise
// seen from outside.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  Vertices V;
  Triangles F;
};

// Length of the diagonal of the axis-aligned bounding box of V (0 when empty).
double BoundingBoxDiagonal(const Vertices& V);

}  // namespace scanimate
