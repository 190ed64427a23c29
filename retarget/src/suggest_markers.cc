#include "scanimate/retarget/suggest_markers.h"

#include <limits>
#include <stdexcept>

#include <Eigen/Core>

#include "scanimate/core/error.h"

namespace scanimate::retarget {

namespace {

Correspondences NearestTriangles(const Mesh& template_reference, const Mesh& target,
                                 const std::vector<int>& template_triangles,
                                 const std::vector<int>* template_labels,
                                 const std::vector<int>* target_labels) {
  auto centroids = [](const Mesh& mesh) {
    Eigen::MatrixX3d c(mesh.F.rows(), 3);
    for (int t = 0; t < mesh.F.rows(); ++t) {
      c.row(t) =
          (mesh.V.row(mesh.F(t, 0)) + mesh.V.row(mesh.F(t, 1)) + mesh.V.row(mesh.F(t, 2))) / 3.0;
    }
    return c;
  };
  const Eigen::MatrixX3d target_centroids = centroids(target);
  const Eigen::RowVector3d template_min = template_reference.V.colwise().minCoeff();
  const Eigen::RowVector3d template_extent =
      template_reference.V.colwise().maxCoeff() - template_min;
  const Eigen::RowVector3d target_min = target.V.colwise().minCoeff();
  const Eigen::RowVector3d target_extent = target.V.colwise().maxCoeff() - target_min;
  Correspondences result;
  std::vector<char> used(target.F.rows(), 0);
  for (int t : template_triangles) {
    const auto& F = template_reference.F;
    const Eigen::RowVector3d c =
        (template_reference.V.row(F(t, 0)) + template_reference.V.row(F(t, 1)) +
         template_reference.V.row(F(t, 2))) /
        3.0;
    Eigen::RowVector3d mapped = target_min;
    for (int d = 0; d < 3; ++d) {
      const double u = template_extent[d] > 0 ? (c[d] - template_min[d]) / template_extent[d] : 0.5;
      mapped[d] += u * target_extent[d];
    }
    int best = -1;
    double best_distance = std::numeric_limits<double>::infinity();
    for (int g = 0; g < target_centroids.rows(); ++g) {
      if (used[g]) continue;
      if (template_labels && (*template_labels)[t] != (*target_labels)[g]) continue;
      const double distance = (target_centroids.row(g) - mapped).squaredNorm();
      if (distance < best_distance) best_distance = distance, best = g;
    }
    if (best < 0) continue;
    used[best] = 1;
    result.pairs.push_back({t, best, ""});
  }
  return result;
}

}  // namespace

Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles) {
  return NearestTriangles(template_reference, target, template_triangles, nullptr, nullptr);
}

Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles,
                                               const std::vector<int>& template_labels,
                                               const std::vector<int>& target_labels) {
  if (template_labels.size() != static_cast<std::size_t>(template_reference.F.rows()) ||
      target_labels.size() != static_cast<std::size_t>(target.F.rows())) {
    throw std::invalid_argument(
        "NearestTriangleCorrespondences: one label per triangle of each mesh");
  }
  return NearestTriangles(template_reference, target, template_triangles, &template_labels,
                          &target_labels);
}

Correspondences SuggestLabelledCorrespondences(const LabelledMesh& template_reference,
                                               const LabelledMesh& target,
                                               const std::vector<int>& template_triangles,
                                               const std::string& output) {
  for (const LabelledMesh* labelled : {&template_reference, &target}) {
    const auto triangles = static_cast<std::size_t>(labelled->mesh->F.rows());
    if (labelled->labels->size() != triangles) {
      throw InputError(labelled->labels_source + ": " + std::to_string(labelled->labels->size()) +
                       " labels for the " + std::to_string(triangles) + " triangles of " +
                       labelled->source);
    }
  }
  for (std::size_t k = 0; k < template_triangles.size(); ++k) {
    const int t = template_triangles[k];
    if (t < 0 || t >= template_reference.mesh->F.rows()) {
      throw InputError(template_reference.source + ": marker triangle " + std::to_string(k) +
                       " is " + std::to_string(t) + ", outside 0.." +
                       std::to_string(template_reference.mesh->F.rows() - 1));
    }
  }
  Correspondences correspondences =
      NearestTriangleCorrespondences(*template_reference.mesh, *target.mesh, template_triangles,
                                     *template_reference.labels, *target.labels);
  for (auto& pair : correspondences.pairs)
    pair.name = "label " + std::to_string((*template_reference.labels)[pair.template_triangle]);
  correspondences.source = output;
  ValidateCorrespondences(correspondences, *template_reference.mesh, *target.mesh, output);
  return correspondences;
}

}  // namespace scanimate::retarget
