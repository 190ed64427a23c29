#include "laplacian.h"

#include <algorithm>
#include <cmath>

namespace scanimate::retarget::internal {
namespace {

// Edge k of a triangle is the edge opposite corner k.
std::array<double, 3> EdgeLengths(const Mesh& mesh, int t) {
  std::array<double, 3> lengths;
  for (int k = 0; k < 3; ++k) {
    const int a = mesh.F(t, (k + 1) % 3);
    const int b = mesh.F(t, (k + 2) % 3);
    lengths[k] = (mesh.V.row(a) - mesh.V.row(b)).norm();
  }
  return lengths;
}

}  // namespace

CotangentWeights MollifiedCotangentWeights(const Mesh& mesh, double relative_margin) {
  const int num_triangles = static_cast<int>(mesh.F.rows());
  std::vector<std::array<double, 3>> lengths(num_triangles);
  double length_sum = 0;
  for (int t = 0; t < num_triangles; ++t) {
    lengths[t] = EdgeLengths(mesh, t);
    length_sum += lengths[t][0] + lengths[t][1] + lengths[t][2];
  }
  const double mean_length = num_triangles > 0 ? length_sum / (3.0 * num_triangles) : 1.0;
  const double margin = relative_margin * (mean_length > 0 ? mean_length : 1.0);

  // The smallest epsilon that gives every triangle l_i + l_j - l_k >= margin.
  double epsilon = 0;
  for (const auto& l : lengths) {
    for (int k = 0; k < 3; ++k) {
      epsilon = std::max(epsilon, margin - (l[(k + 1) % 3] + l[(k + 2) % 3] - l[k]));
    }
  }

  CotangentWeights weights(num_triangles);
  for (int t = 0; t < num_triangles; ++t) {
    std::array<double, 3> l = lengths[t];
    for (double& x : l) x += epsilon;
    // Heron's formula in its numerically stable form (lengths sorted descending).
    std::array<double, 3> s = l;
    std::sort(s.begin(), s.end(), std::greater<>());
    const double product = (s[0] + (s[1] + s[2])) * (s[2] - (s[0] - s[1])) *
                           (s[2] + (s[0] - s[1])) * (s[0] + (s[1] - s[2]));
    const double area = 0.25 * std::sqrt(std::max(product, 0.0));
    for (int k = 0; k < 3; ++k) {
      const double a = l[k], b = l[(k + 1) % 3], c = l[(k + 2) % 3];
      // cot(angle opposite a) = (b^2 + c^2 - a^2) / (4 area); half of it per edge.
      weights[t][k] = area > 0 ? (b * b + c * c - a * a) / (8.0 * area) : 0.0;
    }
  }
  return weights;
}

Eigen::SparseMatrix<double> AssembleLaplacian(const Mesh& mesh, const CotangentWeights& weights) {
  const int n = static_cast<int>(mesh.V.rows());
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(mesh.F.rows() * 12);
  for (int t = 0; t < mesh.F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.F(t, (k + 1) % 3);
      const int j = mesh.F(t, (k + 2) % 3);
      const double w = weights[t][k];
      entries.emplace_back(i, j, -w);
      entries.emplace_back(j, i, -w);
      entries.emplace_back(i, i, w);
      entries.emplace_back(j, j, w);
    }
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(entries.begin(), entries.end());
  L.makeCompressed();
  return L;
}

Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> CornerDifferentials(
    const Mesh& mesh, const CotangentWeights& weights) {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> d(3 * mesh.F.rows(), 3);
  d.setZero();
  for (int t = 0; t < mesh.F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int ci = (k + 1) % 3, cj = (k + 2) % 3;  // corners of the edge opposite k
      const Eigen::RowVector3d edge = mesh.V.row(mesh.F(t, ci)) - mesh.V.row(mesh.F(t, cj));
      d.row(3 * t + ci) += weights[t][k] * edge;
      d.row(3 * t + cj) -= weights[t][k] * edge;
    }
  }
  return d;
}

}  // namespace scanimate::retarget::internal
