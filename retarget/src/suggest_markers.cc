#include "scanimate/retarget/suggest_markers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Core>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"

namespace scanimate::retarget {

namespace {

Correspondences NearestTriangles(const Mesh& template_reference, const Mesh& target,
                                 const std::vector<int>& template_triangles,
                                 const std::vector<int>* template_labels,
                                 const std::vector<int>* target_labels,
                                 const std::vector<char>* target_box_vertices = nullptr) {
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
  // The box the template is mapped onto: the whole target's, or that of the
  // vertices given (the body without what is kept at rest).
  Eigen::RowVector3d target_min = target.V.colwise().minCoeff();
  Eigen::RowVector3d target_max = target.V.colwise().maxCoeff();
  if (target_box_vertices) {
    target_min.setConstant(std::numeric_limits<double>::infinity());
    target_max = -target_min;
    for (int v = 0; v < target.V.rows(); ++v) {
      if (!(*target_box_vertices)[v]) continue;
      target_min = target_min.cwiseMin(target.V.row(v));
      target_max = target_max.cwiseMax(target.V.row(v));
    }
  }
  const Eigen::RowVector3d target_extent = target_max - target_min;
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

// Throws InputError naming the labels file when a label count differs from
// its mesh's triangles, or the template's file when a marker triangle is out
// of range.
void CheckLabelledInputs(const LabelledMesh& template_reference, const LabelledMesh& target,
                         const std::vector<int>& template_triangles) {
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
}

// Classification thresholds, as fractions of the body's height or triangles.
constexpr double kTouchingFraction = 0.02;  // closer than this is touching (3.6 cm at 1.8 m)
constexpr double kFragmentFraction = 0.01;  // fewer triangles than this is a fragment
// More components than this is an unwelded mesh, not a body with parts:
// nothing is classified (ValidateCorrespondences then names the cause).
constexpr int kMaxClassifiedComponents = 1000;
// Vertices of each component compared with every body vertex.
constexpr int kDistanceSamples = 64;

std::string Length(double metres) {
  char text[32];
  if (metres < 0.01) {
    std::snprintf(text, sizeof text, "%.0f mm", metres * 1000);
  } else if (metres < 1) {
    std::snprintf(text, sizeof text, "%.1f cm", metres * 100);
  } else {
    std::snprintf(text, sizeof text, "%.2f m", metres);
  }
  return text;
}

std::string Count(int value) {
  // Built by appending (GCC 12 warns falsely on std::string::insert at -O3).
  const std::string digits = std::to_string(value);
  std::string grouped;
  for (std::size_t k = 0; k < digits.size(); ++k) {
    if (k > 0 && (digits.size() - k) % 3 == 0) grouped.push_back(',');
    grouped.push_back(digits[k]);
  }
  return grouped;
}

std::vector<ScanComponent> Classify(const Mesh& scan, const MeshReport& report) {
  const int num = report.num_components;
  std::vector<ScanComponent> all(num);
  std::vector<char> has_triangles(num, 0);
  for (int t = 0; t < scan.F.rows(); ++t) {
    const int comp = report.vertex_component[scan.F(t, 0)];
    if (!has_triangles[comp]) all[comp].example_triangle = t;
    has_triangles[comp] = 1;
    ++all[comp].triangles;
  }
  std::vector<std::vector<int>> vertices(num);
  for (int v = 0; v < scan.V.rows(); ++v)
    if (has_triangles[report.vertex_component[v]])
      vertices[report.vertex_component[v]].push_back(v);
  std::vector<ScanComponent> parts;
  std::vector<Eigen::RowVector3d> low, high;
  for (int comp = 0; comp < num; ++comp) {
    if (!has_triangles[comp]) continue;
    ScanComponent part = all[comp];
    part.component = comp;
    Eigen::RowVector3d lo = scan.V.row(vertices[comp][0]), hi = lo;
    for (int v : vertices[comp]) lo = lo.cwiseMin(scan.V.row(v)), hi = hi.cwiseMax(scan.V.row(v));
    part.size = (hi - lo).norm();
    part.height = hi.y() - lo.y();
    parts.push_back(part);
    low.push_back(lo);
    high.push_back(hi);
  }
  if (parts.empty()) return parts;
  // The body: the tallest (a pedestal or a base is wide, not tall), then the
  // one with the most triangles.
  std::size_t body = 0;
  for (std::size_t k = 1; k < parts.size(); ++k) {
    if (parts[k].height > parts[body].height ||
        (parts[k].height == parts[body].height && parts[k].triangles > parts[body].triangles))
      body = k;
  }
  parts[body].body = true;
  parts[body].what = "the body";
  const bool classify = static_cast<int>(parts.size()) <= kMaxClassifiedComponents;
  const double touching = kTouchingFraction * parts[body].height;
  const std::vector<int>& body_vertices = vertices[parts[body].component];
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (k == body) continue;
    ScanComponent& part = parts[k];
    const std::vector<int>& own = vertices[part.component];
    const std::size_t stride = std::max<std::size_t>(1, own.size() / kDistanceSamples);
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; classify && i < own.size(); i += stride) {
      for (int b : body_vertices)
        nearest = std::min(nearest, (scan.V.row(own[i]) - scan.V.row(b)).squaredNorm());
    }
    part.distance_to_body = classify ? std::sqrt(nearest) : 0;
    // Unclassified (too many components) or none of the three: body.
    part.body = true;
    part.what = "a part of the body";
    if (classify) {
      const char* not_body = nullptr;
      if (high[k].y() <= low[body].y() + touching) {
        not_body = "below the feet";
      } else if (part.distance_to_body > touching) {
        not_body = "apart from the body";
      } else if (part.triangles < kFragmentFraction * parts[body].triangles) {
        not_body = "a loose fragment";
      }
      if (not_body != nullptr) {
        part.body = false;
        part.what = not_body;
      }
    }
  }
  return parts;
}

std::string Describe(const ScanComponent& part) {
  std::string text = "component " + std::to_string(part.component) + " (" + Count(part.triangles) +
                     " triangles, " + Length(part.size) + " across";
  if (part.what != "the body") text += ", " + Length(part.distance_to_body) + " from the body";
  return text + ", containing triangle " + std::to_string(part.example_triangle) + ")";
}

// FixUnmarkedComponents with the classification already made.
void FixUnmarkedComponents(const Mesh& scan, const MeshReport& report,
                           const std::vector<ScanComponent>& parts,
                           Correspondences* correspondences, std::vector<std::string>* notes) {
  std::vector<int> markers(report.num_components, 0);
  for (const auto& pair : correspondences->pairs)
    ++markers[report.vertex_component[scan.F(pair.target_triangle, 0)]];
  if (static_cast<int>(parts.size()) > kMaxClassifiedComponents) {
    // An unwelded mesh: nothing is fixed, ValidateCorrespondences says why.
    if (notes) {
      notes->push_back(std::to_string(parts.size()) +
                       " components: too many to tell body from other parts (unwelded?)");
    }
    return;
  }
  for (const auto& part : parts) {
    std::string note = Describe(part) + ": ";
    if (!part.body) {
      correspondences->fixed_components.push_back({part.example_triangle, part.what});
      note += part.what + ": fixed (kept at rest)";
    } else if (markers[part.component] == 0) {
      correspondences->fixed_components.push_back({part.example_triangle, "no marker landed"});
      note += part.what + ", but no suggested marker landed on it: fixed (kept at rest)";
    } else {
      note += part.what + ": " + std::to_string(markers[part.component]) + " markers";
    }
    if (notes && (parts.size() > 1 || !part.body)) notes->push_back(note);
  }
}

}  // namespace

std::vector<ScanComponent> ClassifyScanComponents(const Mesh& scan) {
  return Classify(scan, CheckMesh(scan));
}

Correspondences SuggestScanCorrespondences(const LabelledMesh& template_reference,
                                           const LabelledMesh& target,
                                           const std::vector<int>& template_triangles,
                                           const std::string& output,
                                           std::vector<std::string>* notes) {
  CheckLabelledInputs(template_reference, target, template_triangles);
  const Mesh& scan = *target.mesh;
  const MeshReport report = CheckMesh(scan);
  const std::vector<ScanComponent> parts = Classify(scan, report);
  std::vector<const ScanComponent*> part_of(report.num_components, nullptr);
  for (const auto& part : parts) part_of[part.component] = &part;
  // No marker may land on what is not body: a label no template triangle has.
  // The template is mapped onto the body's box, not the pedestal's.
  std::vector<int> labels = *target.labels;
  std::vector<char> body_vertex(scan.V.rows(), 0);
  for (int t = 0; t < scan.F.rows(); ++t) {
    if (!part_of[report.vertex_component[scan.F(t, 0)]]->body) {
      labels[t] = std::numeric_limits<int>::min();
    } else {
      for (int k = 0; k < 3; ++k) body_vertex[scan.F(t, k)] = 1;
    }
  }
  Correspondences correspondences =
      NearestTriangles(*template_reference.mesh, scan, template_triangles,
                       template_reference.labels, &labels, &body_vertex);
  for (auto& pair : correspondences.pairs)
    pair.name = "label " + std::to_string((*template_reference.labels)[pair.template_triangle]);
  FixUnmarkedComponents(scan, report, parts, &correspondences, notes);
  correspondences.source = output;
  ValidateCorrespondences(correspondences, *template_reference.mesh, scan, output);
  return correspondences;
}

void FixUnmarkedComponents(const Mesh& scan, Correspondences* correspondences,
                           std::vector<std::string>* notes) {
  const MeshReport report = CheckMesh(scan);
  FixUnmarkedComponents(scan, report, Classify(scan, report), correspondences, notes);
}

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
  CheckLabelledInputs(template_reference, target, template_triangles);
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
