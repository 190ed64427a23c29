#pragma once
// Cotangent Laplacian of a triangle mesh, made robust for real scans by
// intrinsic mollification (Sharp & Crane, "A Laplacian for Nonmanifold
// Triangle Meshes", 2020): every edge length is lengthened by the same small
// epsilon until each triangle satisfies the triangle inequality by a margin,
// so sliver and zero-area triangles get large but finite weights and every
// element stays positive semi-definite. Weights come from edge lengths alone.
#include <array>
#include <vector>

#include <Eigen/SparseCore>

#include "scanimate/core/mesh.h"

namespace scanimate::retarget::internal {

// Per triangle, the three cotangent half-weights of its edges: weight[k] is
// cot(angle at corner k) / 2, belonging to the edge opposite corner k.
using CotangentWeights = std::vector<std::array<double, 3>>;

// relative_margin: the required triangle-inequality margin as a fraction of
// the mean edge length (Sharp & Crane use 1e-5).
CotangentWeights MollifiedCotangentWeights(const Mesh& mesh, double relative_margin = 1e-5);

// L  #V by #V symmetric, positive semi-definite convention:
//   (L x)_i = sum_j w_ij (x_i - x_j),  w_ij = (cot a_ij + cot b_ij) / 2.
// Rows of unreferenced vertices are empty.
Eigen::SparseMatrix<double> AssembleLaplacian(const Mesh& mesh, const CotangentWeights& weights);

// Per triangle t and corner k (vertex i = F(t,k)), the triangle's own
// differential coordinate of that corner: sum over the other corners j of
// w^t_ij (V_i - V_j). Summed over a vertex's corners it equals (L V)_i.
// Row 3 t + k of the result.
Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> CornerDifferentials(
    const Mesh& mesh, const CotangentWeights& weights);

}  // namespace scanimate::retarget::internal
