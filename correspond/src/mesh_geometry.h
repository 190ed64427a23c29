#pragma once
// Per-triangle and per-vertex geometry the correspondence tools share.
#include <Eigen/Core>

#include "scanimate/core/mesh.h"

namespace scanimate::correspond {

// #F by 3: each triangle's centroid.
Eigen::MatrixX3d TriangleCentroids(const Mesh& mesh);
// #F by 3: each triangle's unit normal (zero for a degenerate one).
Eigen::MatrixX3d TriangleNormals(const Mesh& mesh);
// #V by 3: area-weighted unit vertex normals (zero for an unused vertex).
Vertices VertexNormals(const Mesh& mesh);
// Twice each triangle's area.
Eigen::VectorXd DoubleAreas(const Mesh& mesh);

}  // namespace scanimate::correspond
