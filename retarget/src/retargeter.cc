#include "scanimate/retarget/retargeter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <omp.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/SparseCore>

#include "cholmod_solver.h"
#include "laplacian.h"
#include "locality_order.h"
#include "scanimate/core/checked_file.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "setup_cache.h"

namespace scanimate::retarget {
namespace {

using Clock = std::chrono::steady_clock;
using RowMajorX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMajorX4 = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;
using SparseRowMajor = Eigen::SparseMatrix<double, Eigen::RowMajor>;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Columns: the triangle's two edges from corner 0 and its unit normal, so the
// map between two such frames is the triangle's deformation gradient extended
// to be rigid along the normal.
Eigen::Matrix3d TriangleFrame(const Vertices& V, const Triangles& F, int t) {
  const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
  Eigen::Matrix3d frame;
  frame.col(0) = b - a;
  frame.col(1) = c - a;
  frame.col(2) = frame.col(0).cross(frame.col(1)).normalized();
  return frame;
}

Eigen::Vector3d TriangleCentroid(const Vertices& V, const Triangles& F, int t) {
  return (V.row(F(t, 0)) + V.row(F(t, 1)) + V.row(F(t, 2))).transpose() / 3.0;
}

// Rotation part of the polar decomposition F = R S.
Eigen::Matrix3d PolarRotation(const Eigen::Matrix3d& F) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) *= -1;
  return U * V.transpose();
}

// The rows of `full` listed in `indices` (a sub-matrix of a symmetric matrix).
Eigen::SparseMatrix<double> Submatrix(const Eigen::SparseMatrix<double>& full,
                                      const std::vector<int>& row_of, int num_rows,
                                      const std::vector<int>& col_of, int num_cols) {
  std::vector<Eigen::Triplet<double>> entries;
  for (int j = 0; j < full.outerSize(); ++j) {
    if (col_of[j] < 0) continue;
    for (Eigen::SparseMatrix<double>::InnerIterator it(full, j); it; ++it) {
      if (row_of[it.row()] >= 0) entries.emplace_back(row_of[it.row()], col_of[j], it.value());
    }
  }
  Eigen::SparseMatrix<double> sub(num_rows, num_cols);
  sub.setFromTriplets(entries.begin(), entries.end());
  sub.makeCompressed();
  return sub;
}

}  // namespace

bool RetargetOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (!(body_scale >= 0) || !std::isfinite(body_scale) || body_scale > kMaxBodyScale)
    return fail("body_scale must be 0 (automatic) or a positive number up to " +
                std::to_string(static_cast<int>(kMaxBodyScale)));
  if (!(constraint_weight > 0) || !std::isfinite(constraint_weight) ||
      constraint_weight > kMaxConstraintWeight)
    return fail("constraint_weight must be a positive number up to " +
                std::to_string(static_cast<int>(kMaxConstraintWeight)));
  if (num_threads < 0 || num_threads > kMaxThreads)
    return fail("num_threads must be 0 (all cores) or in 1.." + std::to_string(kMaxThreads));
  if (!(fast_tolerance > 0) || !std::isfinite(fast_tolerance))
    return fail("fast_tolerance must be positive");
  if (max_refinement_steps < 0 || max_refinement_steps > 20)
    return fail("max_refinement_steps must be in 0..20");
  if (!setup_cache.empty() && method != RetargetMethod::kFast)
    return fail("setup_cache: only the fast method has a set-up to cache");
  return true;
}

struct Retargeter::Impl {
  RetargetOptions options;
  RetargetSetupSummary summary;
  RetargetFrameTimings timings;
  int num_threads = 1;

  // Meshes.
  Vertices target_rest;  // in the internal (locality) numbering, as everything below
  Triangles target_triangles;
  std::vector<int> vertex_source;  // internal vertex i is the caller's vertex_source[i]
  Vertices internal_output;
  Triangles template_triangles;
  int num_template_vertices = 0;
  double target_diagonal = 0;

  // Markers: template triangle, target triangle, target component.
  std::vector<int> marker_template, marker_target, marker_component;
  std::vector<Eigen::Matrix3d> marker_rest_frame_inverse;
  std::vector<Eigen::Vector3d> marker_rest_centroid;

  // Components of the target and their translation anchors.
  std::vector<int> vertex_component;  // -1 for unreferenced vertices
  int num_components = 0;
  std::vector<std::vector<int>> component_markers;
  std::vector<std::vector<int>> component_vertices;
  std::vector<Eigen::Vector3d> component_rest_anchor;
  std::vector<int> unreferenced_vertices;
  std::vector<char> referenced;  // per vertex: used by a triangle
  // Components listed in Correspondences::fixed_components stay at rest:
  // their vertices are in neither system (a component has no edge to
  // another, so removing it leaves the others' matrices as they were) and
  // Output leaves them at target_rest.
  std::vector<char> component_fixed;  // per component
  std::vector<char> solved;           // per vertex: referenced and not fixed
  int num_moving_components = 0;

  // Harmonic fields: constrained vertices (of marked target triangles) take
  // the average of their markers' quaternions; the free ones solve
  // L_ff S_f = -L_fc S_c.
  std::vector<int> constrained_vertices;                     // vertex ids
  std::vector<std::vector<int>> constraint_markers;          // per constrained vertex
  std::vector<int> harmonic_free;                            // vertex ids
  Eigen::SparseMatrix<double> harmonic_coupling;             // L_fc, #free by #constrained
  std::unique_ptr<internal::CholmodFactor> harmonic_factor;  // L_ff, direct method
  // Fast method: S = basis * Q, #V by #markers.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> harmonic_basis;
  bool use_basis = false;
  bool use_float_poisson = false;  // fast method: else the double solves

  // Position constraints (PositionConstraints::kMarkers): every vertex of a
  // marked target triangle is attached, per marker of that vertex, to
  //   x' = origin + R_m a + s c_m(posed),
  // the marker's template triangle's rigid motion (rotation R_m, centroid
  // c_m) carried over to the target's place and size (s = body_scale):
  // a = x - o_target + s (o_template - c_m(rest)), origin = o_target - s
  // o_template, with o the centroid of the component's marked triangles on
  // each mesh. Each attachment adds `attach_weight` to the vertex's diagonal
  // and attach_weight * x' to its right-hand side.
  bool attach = false;
  double attach_weight = 0;
  std::vector<int> attach_vertex, attach_marker;  // one entry per (vertex, marker)
  RowMajorX3 attach_offset;                       // a, per entry
  std::vector<Eigen::Vector3d> component_attach_origin;
  std::vector<Eigen::Matrix3d> marker_rotations;  // per frame
  std::vector<Eigen::Vector3d> marker_posed_centroid;

  // Poisson reconstruction. Without attachments one pinned vertex per
  // component fixes the null space: L_pp X_p = U_p - L_pP X_P. With them the
  // system (L + W) X = U + W X' has none and nothing is pinned.
  std::vector<int> poisson_free;                            // vertex ids
  RowMajorX3 pinned_term;                                   // L_pP X_P, #poisson_free by 3
  std::unique_ptr<internal::CholmodFactor> poisson_factor;  // direct
  std::unique_ptr<internal::FloatSupernodalFactor> poisson_float_factor;  // fast
  SparseRowMajor poisson_matrix;                                          // fast: residuals

  // Fragmented-mesh differential coordinates and each vertex's corners.
  // Per vertex v, its corners c in corner_offsets[v] .. corner_offsets[v+1]:
  // the corner's triangle and differential, stored in this order so the
  // per-frame gather reads them sequentially.
  std::vector<int> corner_offsets;  // #V + 1
  std::vector<int> corner_triangle;
  RowMajorX3 corner_differential;

  // Per-frame state and buffers, allocated once.
  RowMajorX4 marker_quaternions, previous_quaternions;
  bool has_previous = false;
  Eigen::Matrix<float, Eigen::Dynamic, 4> marker_quaternions_float;
  RowMajorX4 vertex_quaternions;
  Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor> vertex_quaternions_float;
  Eigen::MatrixXd harmonic_rhs, harmonic_solution, constrained_values;  // column-major
  std::vector<Eigen::Matrix3d> triangle_rotations;
  // Fast method with the basis: the assembly in single precision (the
  // quaternions are float already; half the memory traffic).
  std::vector<Eigen::Matrix3f> triangle_rotations_float;
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> corner_differential_float;
  RowMajorX3 differentials;  // U, #V by 3
  RowMajorX3 poisson_state;  // #poisson_free by 3: the last solution (warm start)
  RowMajorX3 poisson_residual, poisson_step;
  Eigen::MatrixXd poisson_rhs_columns, poisson_solution_columns;
  std::vector<Eigen::Vector3d> component_displacement;

  // The set-up cache (options.setup_cache): read at the start of Build when
  // it holds these inputs' set-up; then nothing is factorised or timed.
  std::optional<internal::SetupCache> cache;
  std::uint64_t cache_key = 0;
  bool ignore_cache = false;  // set up afresh: the file was stale

  void Build(const Mesh& target, const Mesh& template_reference, const Correspondences& c);
  Mesh ValidateAndRenumber(const Mesh& target, const Mesh& template_reference,
                           const Correspondences& c);
  Eigen::SparseMatrix<double> PrecomputeLaplacian(const Mesh& target);
  void PrecomputeHarmonic(const Mesh& target, const Eigen::SparseMatrix<double>& L);
  void PrecomputeAttachments(const Mesh& target, const Eigen::SparseMatrix<double>& L);
  Eigen::SparseMatrix<double> PrecomputePoisson(const Mesh& target,
                                                const Eigen::SparseMatrix<double>& L);
  void AllocateFrameBuffers(const Mesh& target);
  void PrecomputeFast(const Eigen::SparseMatrix<double>& poisson_full);
  void ReadSetupCache(const Mesh& target, const Mesh& template_reference, const Correspondences& c);
  void RestoreFast(const Eigen::SparseMatrix<double>& poisson_full);
  void WriteSetupCache();
  void SetThreads(int threads) {
    num_threads = threads;
    if (poisson_float_factor) poisson_float_factor->set_active_threads(threads);
  }
  void MarkerRotations(const Vertices& posed);
  void HarmonicFieldDirect();
  void HarmonicFieldFast();
  void AssembleDifferentials();
  void AssembleDifferentialsFloat();
  void AddAttachments();
  void PoissonDirect();
  void PoissonFast();
  void MeasureFloatSolveError();
  void Output(const Vertices& posed, const std::optional<Eigen::Vector3d>& root,
              Vertices* caller_out);
};

// The precomputation, in the order of section 4: the inputs checked and
// renumbered, the Laplacian, the harmonic system, the Poisson system, then
// the per-frame buffers and (fast method) the basis and float factor.
void Retargeter::Impl::Build(const Mesh& original_target, const Mesh& template_reference,
                             const Correspondences& original_correspondences) {
  if (options.method == RetargetMethod::kFast && !options.setup_cache.empty() && !ignore_cache)
    ReadSetupCache(original_target, template_reference, original_correspondences);
  const Mesh target =
      ValidateAndRenumber(original_target, template_reference, original_correspondences);
  const Eigen::SparseMatrix<double> L = PrecomputeLaplacian(target);
  const auto factor_start = Clock::now();
  PrecomputeHarmonic(target, L);
  const Eigen::SparseMatrix<double> poisson_full = PrecomputePoisson(target, L);
  summary.factor_seconds = Seconds(factor_start);
  AllocateFrameBuffers(target);
  if (options.method == RetargetMethod::kFast) {
    if (cache) {
      RestoreFast(poisson_full);
    } else {
      PrecomputeFast(poisson_full);
    }
  }
  if (options.method == RetargetMethod::kDirect) {
    summary.frame_strategy = "4 harmonic solves + 3 double Poisson solves";
    summary.frame_strategy_reason = "the paper's direct method (--method direct)";
  }
}

// Validates the correspondences against the meshes (in the caller's
// numbering, so messages name the caller's triangles), renumbers the target
// for memory locality, and sets up markers and components. Returns the
// renumbered target.
Mesh Retargeter::Impl::ValidateAndRenumber(const Mesh& original_target,
                                           const Mesh& template_reference,
                                           const Correspondences& original_correspondences) {
  ValidateCorrespondences(original_correspondences, template_reference, original_target,
                          original_correspondences.source.empty()
                              ? "correspondences"
                              : original_correspondences.source);
  // Problems are reported in the caller's numbering; the work is done in a
  // renumbering with better memory locality, mapped back in Output().
  summary.warnings = CheckMesh(original_target).Summary();
  internal::LocalityOrder locality = internal::OrderForLocality(original_target);
  vertex_source = std::move(locality.vertex_source);
  Correspondences correspondences = original_correspondences;
  for (auto& pair : correspondences.pairs)
    pair.target_triangle = locality.triangle_index[pair.target_triangle];

  num_threads = options.num_threads > 0 ? options.num_threads : omp_get_num_procs();
  const Mesh& target = locality.mesh;
  target_rest = target.V;
  target_triangles = target.F;
  template_triangles = template_reference.F;
  num_template_vertices = static_cast<int>(template_reference.V.rows());
  const int n = static_cast<int>(target.V.rows());
  const int num_triangles = static_cast<int>(target.F.rows());
  const int num_markers = static_cast<int>(correspondences.pairs.size());
  target_diagonal = BoundingBoxDiagonal(target.V);
  summary.target_vertices = n;
  summary.target_triangles = num_triangles;
  summary.markers = num_markers;

  const MeshReport report = CheckMesh(target);
  referenced.assign(n, 0);
  for (int t = 0; t < num_triangles; ++t)
    for (int k = 0; k < 3; ++k) referenced[target.F(t, k)] = 1;

  // Components: renumber those with triangles densely.
  std::vector<int> component_id(report.num_components, -1);
  vertex_component.assign(n, -1);
  for (int v = 0; v < n; ++v) {
    if (!referenced[v]) {
      unreferenced_vertices.push_back(v);
      continue;
    }
    int& id = component_id[report.vertex_component[v]];
    if (id < 0) id = num_components++;
    vertex_component[v] = id;
  }
  component_markers.assign(num_components, {});
  component_vertices.assign(num_components, {});
  for (int v = 0; v < n; ++v)
    if (vertex_component[v] >= 0) component_vertices[vertex_component[v]].push_back(v);
  component_fixed.assign(num_components, 0);
  for (const auto& fixed : correspondences.fixed_components) {
    const int t = locality.triangle_index[fixed.target_triangle];
    component_fixed[vertex_component[target.F(t, 0)]] = 1;
  }
  solved.assign(n, 0);
  for (int v = 0; v < n; ++v) solved[v] = referenced[v] && !component_fixed[vertex_component[v]];
  for (int comp = 0; comp < num_components; ++comp) {
    if (component_fixed[comp]) {
      ++summary.fixed_components;
      summary.fixed_vertices += static_cast<int>(component_vertices[comp].size());
    } else {
      ++num_moving_components;
    }
  }

  for (int m = 0; m < num_markers; ++m) {
    const auto& pair = correspondences.pairs[m];
    marker_template.push_back(pair.template_triangle);
    marker_target.push_back(pair.target_triangle);
    const int comp = vertex_component[target.F(pair.target_triangle, 0)];
    marker_component.push_back(comp);
    component_markers[comp].push_back(m);
    marker_rest_frame_inverse.push_back(
        TriangleFrame(template_reference.V, template_reference.F, pair.template_triangle)
            .inverse());
    marker_rest_centroid.push_back(
        TriangleCentroid(template_reference.V, template_reference.F, pair.template_triangle));
  }
  component_rest_anchor.assign(num_components, Eigen::Vector3d::Zero());
  for (int comp = 0; comp < num_components; ++comp) {
    if (component_fixed[comp]) continue;  // no markers: it is not moved
    for (int m : component_markers[comp])
      component_rest_anchor[comp] += TriangleCentroid(target.V, target.F, marker_target[m]);
    component_rest_anchor[comp] /= static_cast<double>(component_markers[comp].size());
  }
  // The body's size: a fixed component (a pedestal) does not move and must
  // not scale the motion.
  double moving_diagonal = target_diagonal;
  if (summary.fixed_components > 0) {
    Eigen::RowVector3d low = Eigen::RowVector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::RowVector3d high = -low;
    for (int v = 0; v < n; ++v) {
      if (!solved[v]) continue;
      low = low.cwiseMin(target.V.row(v));
      high = high.cwiseMax(target.V.row(v));
    }
    moving_diagonal = (high - low).norm();
  }
  summary.body_scale = options.body_scale > 0
                           ? options.body_scale
                           : moving_diagonal / BoundingBoxDiagonal(template_reference.V);
  return std::move(locality.mesh);
}

// The cotangent Laplacian of the target (returned) and the fragmented mesh's
// differential coordinates per corner.
Eigen::SparseMatrix<double> Retargeter::Impl::PrecomputeLaplacian(const Mesh& target) {
  const int n = static_cast<int>(target.V.rows());
  const int num_triangles = static_cast<int>(target.F.rows());
  const auto weights = internal::MollifiedCotangentWeights(target);
  Eigen::SparseMatrix<double> L = internal::AssembleLaplacian(target, weights);
  const RowMajorX3 differentials_by_corner = internal::CornerDifferentials(target, weights);
  corner_offsets.assign(n + 1, 0);
  for (int t = 0; t < num_triangles; ++t)
    for (int k = 0; k < 3; ++k) ++corner_offsets[target.F(t, k) + 1];
  for (int v = 0; v < n; ++v) corner_offsets[v + 1] += corner_offsets[v];
  corner_triangle.resize(3 * static_cast<size_t>(num_triangles));
  corner_differential.resize(3 * static_cast<size_t>(num_triangles), 3);
  {
    std::vector<int> fill(corner_offsets.begin(), corner_offsets.end() - 1);
    for (int t = 0; t < num_triangles; ++t) {
      for (int k = 0; k < 3; ++k) {
        const int slot = fill[target.F(t, k)]++;
        corner_triangle[slot] = t;
        corner_differential.row(slot) = differentials_by_corner.row(3 * t + k);
      }
    }
  }
  return L;
}

// Harmonic fields: the constrained vertices (of marked triangles), the free
// ones, their coupling L_fc and the factor of L_ff.
void Retargeter::Impl::PrecomputeHarmonic(const Mesh& target,
                                          const Eigen::SparseMatrix<double>& L) {
  const int n = static_cast<int>(target.V.rows());
  const int num_markers = static_cast<int>(marker_target.size());
  std::vector<int> constrained_index(n, -1);
  for (int m = 0; m < num_markers; ++m) {
    for (int k = 0; k < 3; ++k) {
      const int v = target.F(marker_target[m], k);
      if (constrained_index[v] < 0) {
        constrained_index[v] = static_cast<int>(constrained_vertices.size());
        constrained_vertices.push_back(v);
        constraint_markers.emplace_back();
      }
      constraint_markers[constrained_index[v]].push_back(m);
    }
  }
  std::vector<int> harmonic_index(n, -1);
  for (int v = 0; v < n; ++v) {
    if (solved[v] && constrained_index[v] < 0) {
      harmonic_index[v] = static_cast<int>(harmonic_free.size());
      harmonic_free.push_back(v);
    }
  }
  summary.constrained_vertices = static_cast<int>(constrained_vertices.size());
  const int num_free = static_cast<int>(harmonic_free.size());
  const int num_constrained = static_cast<int>(constrained_vertices.size());
  harmonic_coupling = Submatrix(L, harmonic_index, num_free, constrained_index, num_constrained);

  if (num_free > 0 && !(cache && cache->use_basis)) {
    harmonic_factor = std::make_unique<internal::CholmodFactor>(
        Submatrix(L, harmonic_index, num_free, harmonic_index, num_free), options.ordering,
        "harmonic system of the target");
  }
}

// Position constraints: the attachments of the marked triangles' vertices
// and their weight, relative to the Laplacian's mean diagonal entry so that
// it means the same at any resolution and size.
void Retargeter::Impl::PrecomputeAttachments(const Mesh& target,
                                             const Eigen::SparseMatrix<double>& L) {
  double diagonal_sum = 0;
  int diagonal_count = 0;
  for (int v = 0; v < L.rows(); ++v) {
    if (!solved[v]) continue;
    diagonal_sum += L.coeff(v, v);
    ++diagonal_count;
  }
  attach_weight = options.constraint_weight * diagonal_sum / std::max(diagonal_count, 1);
  const double s = summary.body_scale;
  std::vector<Eigen::Vector3d> template_origin(num_components, Eigen::Vector3d::Zero());
  component_attach_origin.assign(num_components, Eigen::Vector3d::Zero());
  for (int comp = 0; comp < num_components; ++comp) {
    if (component_fixed[comp]) continue;
    for (int m : component_markers[comp]) template_origin[comp] += marker_rest_centroid[m];
    template_origin[comp] /= static_cast<double>(component_markers[comp].size());
    component_attach_origin[comp] = component_rest_anchor[comp] - s * template_origin[comp];
  }
  const int num_markers = static_cast<int>(marker_target.size());
  attach_offset.resize(3 * num_markers, 3);
  for (int m = 0; m < num_markers; ++m) {
    const int comp = marker_component[m];
    for (int k = 0; k < 3; ++k) {
      const int v = target.F(marker_target[m], k);
      attach_offset.row(static_cast<int>(attach_vertex.size())) =
          target.V.row(v) - component_rest_anchor[comp].transpose() +
          s * (template_origin[comp] - marker_rest_centroid[m]).transpose();
      attach_vertex.push_back(v);
      attach_marker.push_back(m);
    }
  }
  marker_rotations.resize(num_markers);
  marker_posed_centroid.resize(num_markers);
  summary.attached_vertices = static_cast<int>(constrained_vertices.size());
  summary.constraint_weight = attach_weight;
}

// Poisson reconstruction: one pinned vertex per component (none with
// attachments), the pinned term and the factor of L_pp (returned, the fast
// method's residuals need it).
Eigen::SparseMatrix<double> Retargeter::Impl::PrecomputePoisson(
    const Mesh& target, const Eigen::SparseMatrix<double>& L) {
  const int n = static_cast<int>(target.V.rows());
  if (attach) PrecomputeAttachments(target, L);
  // Pin the first vertex of each component's first marker (without
  // attachments: they fix the null space themselves).
  std::vector<int> poisson_index(n, -1), pinned_index(n, -1);
  std::vector<int> pinned;
  for (int comp = 0; comp < num_components && !attach; ++comp) {
    if (component_fixed[comp]) continue;
    const int v = target.F(marker_target[component_markers[comp][0]], 0);
    pinned_index[v] = static_cast<int>(pinned.size());
    pinned.push_back(v);
  }
  for (int v = 0; v < n; ++v) {
    if (solved[v] && pinned_index[v] < 0) {
      poisson_index[v] = static_cast<int>(poisson_free.size());
      poisson_free.push_back(v);
    }
  }
  const int num_poisson = static_cast<int>(poisson_free.size());
  Eigen::SparseMatrix<double> poisson_full =
      Submatrix(L, poisson_index, num_poisson, poisson_index, num_poisson);
  if (attach) {
    for (int v : attach_vertex)
      poisson_full.coeffRef(poisson_index[v], poisson_index[v]) += attach_weight;
    poisson_full.makeCompressed();
  }
  {
    RowMajorX3 pinned_rest(pinned.size(), 3);
    for (size_t k = 0; k < pinned.size(); ++k) pinned_rest.row(k) = target.V.row(pinned[k]);
    pinned_term =
        Submatrix(L, poisson_index, num_poisson, pinned_index, static_cast<int>(pinned.size())) *
        pinned_rest;
  }
  if (num_poisson > 0 && !(cache && cache->use_float_poisson)) {
    poisson_factor = std::make_unique<internal::CholmodFactor>(poisson_full, options.ordering,
                                                               "Poisson system of the target");
    summary.ordering = poisson_factor->ordering_name();
    summary.factor_nonzeros = poisson_factor->factor_nonzeros();
    summary.orderings_tried = poisson_factor->orderings_tried();
  }
  return poisson_full;
}

void Retargeter::Impl::AllocateFrameBuffers(const Mesh& target) {
  const int n = static_cast<int>(target.V.rows());
  const int num_triangles = static_cast<int>(target.F.rows());
  const int num_markers = static_cast<int>(marker_target.size());
  const int num_free = static_cast<int>(harmonic_free.size());
  const int num_constrained = static_cast<int>(constrained_vertices.size());
  const int num_poisson = static_cast<int>(poisson_free.size());

  // Per-frame buffers.
  marker_quaternions.resize(num_markers, 4);
  previous_quaternions.resize(num_markers, 4);
  marker_quaternions_float.resize(num_markers, 4);
  vertex_quaternions.setZero(n, 4);
  constrained_values.resize(num_constrained, 4);
  harmonic_rhs.resize(num_free, 4);
  harmonic_solution.resize(num_free, 4);
  triangle_rotations.resize(num_triangles);
  differentials.setZero(n, 3);
  internal_output.resize(n, 3);
  poisson_state.resize(num_poisson, 3);
  for (int k = 0; k < num_poisson; ++k) poisson_state.row(k) = target.V.row(poisson_free[k]);
  poisson_residual.resize(num_poisson, 3);
  poisson_step.resize(num_poisson, 3);
  poisson_rhs_columns.resize(num_poisson, 3);
  poisson_solution_columns.resize(num_poisson, 3);
  component_displacement.resize(num_components);
}

// The fastest of a few runs of `work`, in milliseconds: the minimum is what
// the machine can do, the rest is other processes' interference.
template <typename Work>
double FastestMilliseconds(int runs, Work&& work) {
  double best = std::numeric_limits<double>::infinity();
  for (int run = 0; run < runs; ++run) {
    const auto start = Clock::now();
    work();
    best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  return best;
}

// Fast method: the per-frame strategy, chosen by timing the candidates on
// this machine and mesh (a flop count is not a time: a dense float product
// streams memory at full speed, a supernodal triangular solve does not).
//   harmonic fields: the per-marker basis product (float, #V by #markers)
//                    against the four double solves of the direct method;
//   Poisson:         a float correction from the previous frame (one float
//                    solve plus a double residual) against the double solves.
void Retargeter::Impl::PrecomputeFast(const Eigen::SparseMatrix<double>& poisson_full) {
  constexpr int kTimingRuns = 3;
  const int n = static_cast<int>(target_rest.rows());
  const int num_markers = static_cast<int>(marker_target.size());
  const int num_free = static_cast<int>(harmonic_free.size());
  const int num_constrained = static_cast<int>(constrained_vertices.size());
  std::string reason;
  auto ms = [](double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f ms", value);
    return std::string(text);
  };

  // Harmonic fields. The product's time does not depend on the basis's
  // values, so it is timed on the zeroed buffer before the basis is solved.
  const auto basis_start = Clock::now();
  const bool basis_fits = 4.0 * n * num_markers < 2.0 * (1 << 30);
  use_basis = false;  // also with nothing free: the direct path then only copies values
  if (harmonic_factor && basis_fits) {
    harmonic_basis.setZero(n, num_markers);
    vertex_quaternions_float.resize(n, 4);
    marker_quaternions.setZero();
    marker_quaternions.col(0).setOnes();
    use_basis = true;
    const double product_ms = FastestMilliseconds(kTimingRuns, [this] { HarmonicFieldFast(); });
    use_basis = false;
    const double solve_ms = FastestMilliseconds(kTimingRuns, [this] { HarmonicFieldDirect(); });
    use_basis = product_ms < solve_ms;
    reason += "harmonic: basis product " + ms(product_ms) + " vs 4 double solves " + ms(solve_ms);
  } else if (harmonic_factor) {
    reason += "harmonic: no basis (" + std::to_string(num_markers) +
              " markers would need more than 2 GiB)";
  }
  if (use_basis && harmonic_factor) {
    // Column m: the harmonic field that is 1 on marker m's constraint
    // weights and 0 on every other marker's.
    Eigen::MatrixXd constraint_basis = Eigen::MatrixXd::Zero(num_constrained, num_markers);
    for (int c = 0; c < num_constrained; ++c) {
      for (int m : constraint_markers[c])
        constraint_basis(c, m) += 1.0 / constraint_markers[c].size();
    }
    Eigen::MatrixXd rhs = -(harmonic_coupling * constraint_basis);
    Eigen::MatrixXd solution(num_free, num_markers);
    {
      const internal::ScopedParallelBlas parallel_blas;  // one wide solve
      harmonic_factor->Solve(rhs.data(), num_markers, solution.data());
    }
    for (int f = 0; f < num_free; ++f)
      harmonic_basis.row(harmonic_free[f]) = solution.row(f).cast<float>();
    for (int c = 0; c < num_constrained; ++c)
      harmonic_basis.row(constrained_vertices[c]) = constraint_basis.row(c).cast<float>();
    harmonic_factor.reset();  // not needed per frame any more
    triangle_rotations_float.resize(target_triangles.rows());
    corner_differential_float = corner_differential.cast<float>();
  } else if (!use_basis) {
    harmonic_basis.resize(0, 0);
    vertex_quaternions_float.resize(0, 4);
  }
  summary.basis_seconds = Seconds(basis_start);
  summary.harmonic_basis = use_basis;

  // Poisson: both timed from the rest state with the rest differentials
  // (U = L X_rest), the correction on a zero residual costs what any does.
  use_float_poisson = false;
  if (poisson_factor) {
    poisson_float_factor = poisson_factor->ToFloat(num_threads);
    poisson_matrix = poisson_full;
    poisson_matrix.makeCompressed();
    MeasureFloatSolveError();
    differentials.setZero();
    const int max_steps = options.max_refinement_steps;
    options.max_refinement_steps = 0;  // time one step
    const double float_ms = FastestMilliseconds(kTimingRuns, [this] { PoissonFast(); });
    options.max_refinement_steps = max_steps;
    const double double_ms = FastestMilliseconds(kTimingRuns, [this] { PoissonDirect(); });
    has_previous = false;
    for (size_t k = 0; k < poisson_free.size(); ++k)
      poisson_state.row(k) = target_rest.row(poisson_free[k]);
    use_float_poisson = float_ms < double_ms;
    if (use_float_poisson) {
      poisson_factor.reset();
    } else {
      poisson_float_factor.reset();
      poisson_matrix.resize(0, 0);
    }
    if (!reason.empty()) reason += "; ";
    reason += "Poisson: float correction " + ms(float_ms) + " vs 3 double solves " + ms(double_ms);
  }
  summary.frame_strategy =
      std::string(use_basis ? "harmonic basis product" : "4 harmonic solves") + " + " +
      (use_float_poisson ? "float Poisson correction" : "3 double Poisson solves");
  summary.frame_strategy_reason =
      "timed at set-up, fastest of " + std::to_string(kTimingRuns) + " runs: " + reason;
}

// Quaternion of each marker's rotation reference -> pose, with signs kept in
// one hemisphere: each marker's continues its previous frame's; on a first
// frame all follow the least-rotated marker's (w >= 0).
void Retargeter::Impl::MarkerRotations(const Vertices& posed) {
  const int num_markers = static_cast<int>(marker_template.size());
  for (int m = 0; m < num_markers; ++m) {
    const Eigen::Matrix3d F =
        TriangleFrame(posed, template_triangles, marker_template[m]) * marker_rest_frame_inverse[m];
    const Eigen::Matrix3d R = PolarRotation(F);
    if (attach) {
      marker_rotations[m] = R;
      marker_posed_centroid[m] = TriangleCentroid(posed, template_triangles, marker_template[m]);
    }
    const Eigen::Quaterniond q(R);
    marker_quaternions.row(m) << q.w(), q.x(), q.y(), q.z();
  }
  if (has_previous) {
    for (int m = 0; m < num_markers; ++m) {
      if (marker_quaternions.row(m).dot(previous_quaternions.row(m)) < 0)
        marker_quaternions.row(m) *= -1;
    }
  } else {
    int reference = 0;
    marker_quaternions.col(0).cwiseAbs().maxCoeff(&reference);
    if (marker_quaternions(reference, 0) < 0) marker_quaternions.row(reference) *= -1;
    for (int m = 0; m < num_markers; ++m) {
      if (marker_quaternions.row(m).dot(marker_quaternions.row(reference)) < 0)
        marker_quaternions.row(m) *= -1;
    }
  }
  previous_quaternions = marker_quaternions;
  has_previous = true;
}

void Retargeter::Impl::HarmonicFieldDirect() {
  for (size_t c = 0; c < constrained_vertices.size(); ++c) {
    Eigen::RowVector4d value = Eigen::RowVector4d::Zero();
    for (int m : constraint_markers[c]) value += marker_quaternions.row(m);
    value /= static_cast<double>(constraint_markers[c].size());
    constrained_values.row(c) = value;
    vertex_quaternions.row(constrained_vertices[c]) = value;
  }
  if (!harmonic_free.empty()) {
    harmonic_rhs.noalias() = harmonic_coupling * constrained_values;
    harmonic_rhs *= -1.0;
    harmonic_factor->SolveEachColumn(harmonic_rhs.data(), 4, harmonic_solution.data());
    for (size_t f = 0; f < harmonic_free.size(); ++f)
      vertex_quaternions.row(harmonic_free[f]) = harmonic_solution.row(f);
  }
}

void Retargeter::Impl::HarmonicFieldFast() {
  if (!use_basis) {
    HarmonicFieldDirect();
    return;
  }
  marker_quaternions_float = marker_quaternions.cast<float>();
  const int n = static_cast<int>(harmonic_basis.rows());
  constexpr int kBlock = 2048;
#pragma omp parallel for num_threads(num_threads) schedule(static)
  for (int start = 0; start < n; start += kBlock) {
    const int rows = std::min(kBlock, n - start);
    vertex_quaternions_float.middleRows(start, rows).noalias() =
        harmonic_basis.middleRows(start, rows) * marker_quaternions_float;
  }
}

// Per triangle: the normalised mean of its vertices' quaternions rotates the
// triangle about itself; per vertex, U = sum over its corners of the rotated
// corner differentials (the fragmented mesh summed back, paper eq. 2).
void Retargeter::Impl::AssembleDifferentials() {
  const int num_triangles = static_cast<int>(target_triangles.rows());
#pragma omp parallel for num_threads(num_threads) schedule(static)
  for (int t = 0; t < num_triangles; ++t) {
    Eigen::Vector4d sum = vertex_quaternions.row(target_triangles(t, 0)) +
                          vertex_quaternions.row(target_triangles(t, 1)) +
                          vertex_quaternions.row(target_triangles(t, 2));
    const double norm = sum.norm();
    // Opposite quaternions can only cancel if the field is inconsistent; keep
    // the triangle unrotated rather than produce NaN.
    const Eigen::Quaterniond q = norm > 1e-12 ? Eigen::Quaterniond(sum[0] / norm, sum[1] / norm,
                                                                   sum[2] / norm, sum[3] / norm)
                                              : Eigen::Quaterniond::Identity();
    triangle_rotations[t] = q.toRotationMatrix();
  }
  const int n = static_cast<int>(target_rest.rows());
#pragma omp parallel for num_threads(num_threads) schedule(static)
  for (int v = 0; v < n; ++v) {
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    for (int c = corner_offsets[v]; c < corner_offsets[v + 1]; ++c) {
      u.noalias() +=
          triangle_rotations[corner_triangle[c]] * corner_differential.row(c).transpose();
    }
    differentials.row(v) = u.transpose();
  }
}

// The same from the basis's float quaternions, in float, summed in double.
void Retargeter::Impl::AssembleDifferentialsFloat() {
  const int num_triangles = static_cast<int>(target_triangles.rows());
#pragma omp parallel for num_threads(num_threads) schedule(static)
  for (int t = 0; t < num_triangles; ++t) {
    Eigen::Vector4f sum = vertex_quaternions_float.row(target_triangles(t, 0)) +
                          vertex_quaternions_float.row(target_triangles(t, 1)) +
                          vertex_quaternions_float.row(target_triangles(t, 2));
    const float norm = sum.norm();
    const Eigen::Quaternionf q = norm > 1e-12f ? Eigen::Quaternionf(sum[0] / norm, sum[1] / norm,
                                                                    sum[2] / norm, sum[3] / norm)
                                               : Eigen::Quaternionf::Identity();
    triangle_rotations_float[t] = q.toRotationMatrix();
  }
  const int n = static_cast<int>(target_rest.rows());
#pragma omp parallel for num_threads(num_threads) schedule(static)
  for (int v = 0; v < n; ++v) {
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    for (int c = corner_offsets[v]; c < corner_offsets[v + 1]; ++c) {
      u += (triangle_rotations_float[corner_triangle[c]] *
            corner_differential_float.row(c).transpose())
               .cast<double>();
    }
    differentials.row(v) = u.transpose();
  }
}

// The attachments' right-hand-side terms, added into U (their diagonal
// weights are in the factored matrix).
void Retargeter::Impl::AddAttachments() {
  const double s = summary.body_scale;
  for (size_t e = 0; e < attach_vertex.size(); ++e) {
    const int m = attach_marker[e];
    const Eigen::Vector3d x = component_attach_origin[marker_component[m]] +
                              marker_rotations[m] * attach_offset.row(e).transpose() +
                              s * marker_posed_centroid[m];
    differentials.row(attach_vertex[e]) += attach_weight * x.transpose();
  }
}

void Retargeter::Impl::PoissonDirect() {
  const int num_poisson = static_cast<int>(poisson_free.size());
  if (num_poisson == 0) return;
  for (int k = 0; k < num_poisson; ++k)
    poisson_rhs_columns.row(k) = differentials.row(poisson_free[k]) - pinned_term.row(k);
  poisson_factor->SolveEachColumn(poisson_rhs_columns.data(), 3, poisson_solution_columns.data());
  poisson_state = poisson_solution_columns;
}

// Iterative refinement across frames: the float factor solves only for the
// correction from the previous frame's solution, with the residual in double,
// so its error scales with the motion between frames, not with the mesh.
void Retargeter::Impl::PoissonFast() {
  const int num_poisson = static_cast<int>(poisson_free.size());
  if (num_poisson == 0) return;
  // One float solve leaves about float_solve_error * |correction|; a safety
  // factor covers right-hand sides less benign than the set-up's test.
  const double step_limit =
      options.fast_tolerance * target_diagonal / (4.0 * summary.float_solve_error + 1e-300);
  for (int step = 0; step <= options.max_refinement_steps; ++step) {
    const int* outer = poisson_matrix.outerIndexPtr();
    const int* inner = poisson_matrix.innerIndexPtr();
    const double* value = poisson_matrix.valuePtr();
#pragma omp parallel for num_threads(num_threads) schedule(static)
    for (int k = 0; k < num_poisson; ++k) {
      Eigen::RowVector3d r = differentials.row(poisson_free[k]) - pinned_term.row(k);
      for (int e = outer[k]; e < outer[k + 1]; ++e) r -= value[e] * poisson_state.row(inner[e]);
      poisson_residual.row(k) = r;
    }
    poisson_float_factor->Solve3(poisson_residual.data(), poisson_step.data());
    poisson_state += poisson_step;
    ++timings.poisson_solves;
    const double largest_step = poisson_step.rowwise().norm().maxCoeff();
    if (!(largest_step > step_limit)) break;
  }
}

// Solves for a known solution (the rest shape relative to the pinned
// vertices, of the mesh's own size) and keeps the relative error.
// The cache file, when it holds the set-up of exactly these inputs on this
// many cores; anything else (missing, damaged, other inputs) is noted in the
// summary and set-up runs as without one, then writes it.
void Retargeter::Impl::ReadSetupCache(const Mesh& target, const Mesh& template_reference,
                                      const Correspondences& c) {
  cache_key = internal::SetupCacheKey(target, template_reference, c, options, omp_get_num_procs());
  const std::string file = options.setup_cache.string();
  std::string why;
  cache = internal::ReadSetupCacheFile(options.setup_cache, &why);
  if (cache && cache->key != cache_key) {
    cache.reset();
    why = "for other inputs";
  }
  summary.setup_cache_note = cache ? "read from " + file : file + ": " + why + ", set up afresh";
}

// Fast method from the cache: the per-frame strategy set-up chose, with the
// basis and float factor as it made them (checked against this target's
// system by one solve); a double factor the strategy uses was made as usual.
void Retargeter::Impl::RestoreFast(const Eigen::SparseMatrix<double>& poisson_full) {
  const int n = static_cast<int>(target_rest.rows());
  const int num_markers = static_cast<int>(marker_target.size());
  if (cache->use_basis) {
    if (cache->harmonic_basis.rows() != n || cache->harmonic_basis.cols() != num_markers)
      throw internal::StaleSetupCache{"its harmonic basis does not fit the inputs"};
    harmonic_basis = std::move(cache->harmonic_basis);
    use_basis = true;
    vertex_quaternions_float.resize(n, 4);
    triangle_rotations_float.resize(target_triangles.rows());
    corner_differential_float = corner_differential.cast<float>();
  }
  summary.harmonic_basis = use_basis;
  if (cache->use_float_poisson) {
    if (cache->factor_size != static_cast<int>(poisson_free.size()))
      throw internal::StaleSetupCache{"its factor does not fit the inputs"};
    for (auto& node : cache->supernodes) node.top_rows_from = node.num_rows;
    poisson_float_factor = std::make_unique<internal::FloatSupernodalFactor>(
        cache->factor_size, std::move(cache->permutation), std::move(cache->supernodes),
        std::move(cache->rows), std::move(cache->values), num_threads);
    poisson_matrix = poisson_full;
    poisson_matrix.makeCompressed();
    use_float_poisson = true;
    try {
      MeasureFloatSolveError();
    } catch (const InputError& e) {
      throw internal::StaleSetupCache{e.what()};
    }
    if (summary.float_solve_error > 2 * cache->float_solve_error + 1e-9)
      throw internal::StaleSetupCache{"its factor does not solve this target's system"};
    summary.ordering = cache->ordering;
    summary.orderings_tried = cache->orderings_tried;
    summary.factor_nonzeros = cache->factor_nonzeros;
  }
  summary.frame_strategy = cache->frame_strategy;
  summary.frame_strategy_reason = cache->frame_strategy_reason + " (read from the set-up cache)";
  summary.setup_from_cache = true;
  SetThreads(std::min(cache->frame_threads, num_threads));
  summary.frame_threads = num_threads;
}

// After a set-up that ran: the file for the next start. The double factors
// are not kept (a strategy that uses them makes them again at each start).
void Retargeter::Impl::WriteSetupCache() {
  internal::SetupCache out;
  out.key = cache_key;
  out.use_basis = use_basis;
  if (use_basis) out.harmonic_basis = harmonic_basis;
  out.use_float_poisson = use_float_poisson;
  if (use_float_poisson) {
    out.factor_size = poisson_float_factor->size();
    out.permutation = poisson_float_factor->permutation();
    out.supernodes = poisson_float_factor->supernodes();
    out.rows = poisson_float_factor->rows();
    out.values = poisson_float_factor->values();
  }
  out.frame_threads = num_threads;
  out.ordering = summary.ordering;
  out.orderings_tried = summary.orderings_tried;
  out.frame_strategy = summary.frame_strategy;
  out.frame_strategy_reason = summary.frame_strategy_reason;
  out.factor_nonzeros = summary.factor_nonzeros;
  out.float_solve_error = summary.float_solve_error;
  try {
    WriteCheckedFile(options.setup_cache, internal::EncodeSetupCache(out));
    summary.setup_cache_note += "; written for the next start";
  } catch (const std::exception& e) {
    summary.setup_cache_note += std::string("; not written: ") + e.what();
  }
}

void Retargeter::Impl::MeasureFloatSolveError() {
  const int num_poisson = static_cast<int>(poisson_free.size());
  RowMajorX3 known(num_poisson, 3), rhs(num_poisson, 3), solved(num_poisson, 3);
  for (int k = 0; k < num_poisson; ++k) {
    const int comp = vertex_component[poisson_free[k]];
    known.row(k) = target_rest.row(poisson_free[k]) -
                   target_rest.row(target_triangles(marker_target[component_markers[comp][0]], 0));
  }
  rhs = poisson_matrix * known;
  poisson_float_factor->Solve3(rhs.data(), solved.data());
  const double scale = known.rowwise().norm().maxCoeff();
  summary.float_solve_error =
      scale > 0 ? (solved - known).rowwise().norm().maxCoeff() / scale : 0.0;
  if (!std::isfinite(summary.float_solve_error) || summary.float_solve_error > 1e-2) {
    throw InputError("target mesh: the single-precision factor is too inaccurate (relative error " +
                     std::to_string(summary.float_solve_error) +
                     "); the mesh is too ill-conditioned for the fast method, use the direct one");
  }
}

void Retargeter::Impl::Output(const Vertices& posed, const std::optional<Eigen::Vector3d>& root,
                              Vertices* caller_out) {
  Vertices* out = &internal_output;
  // Pinned, unreferenced and fixed vertices start at rest (fixed ones stay).
  *out = target_rest;
  for (size_t k = 0; k < poisson_free.size(); ++k) out->row(poisson_free[k]) = poisson_state.row(k);

  Eigen::Vector3d overall = Eigen::Vector3d::Zero();
  for (int comp = 0; comp < num_components; ++comp) {
    if (component_fixed[comp]) continue;
    Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
    if (options.translation == TranslationMode::kRoot && !attach) {
      displacement = *root;
    } else if (options.translation == TranslationMode::kMarkerCentroid || attach) {
      for (int m : component_markers[comp])
        displacement += TriangleCentroid(posed, template_triangles, marker_template[m]) -
                        marker_rest_centroid[m];
      displacement /= static_cast<double>(component_markers[comp].size());
    }
    overall += displacement;
    if (attach) continue;  // the attachments placed the component
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
    for (int m : component_markers[comp])
      anchor += TriangleCentroid(*out, target_triangles, marker_target[m]);
    anchor /= static_cast<double>(component_markers[comp].size());
    const Eigen::RowVector3d shift =
        (component_rest_anchor[comp] + summary.body_scale * displacement - anchor).transpose();
    for (int v : component_vertices[comp]) out->row(v) += shift;
  }
  // Unreferenced vertices carry no surface: they follow the mean translation.
  if (num_moving_components > 0) overall /= num_moving_components;
  for (int v : unreferenced_vertices)
    out->row(v) = target_rest.row(v) + summary.body_scale * overall.transpose();

  if (caller_out->rows() != target_rest.rows()) caller_out->resize(target_rest.rows(), 3);
  for (size_t i = 0; i < vertex_source.size(); ++i)
    caller_out->row(vertex_source[i]) = internal_output.row(i);
}

Retargeter::Retargeter(const Mesh& target, const Mesh& template_reference,
                       const Correspondences& correspondences, const RetargetOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("retarget options: " + why);
  const auto start = Clock::now();
  auto fresh = [&](bool ignore_cache) {
    impl_ = std::make_unique<Impl>();
    impl_->options = options;
    impl_->attach = options.constraints == PositionConstraints::kMarkers;
    impl_->ignore_cache = ignore_cache;
  };
  fresh(false);
  try {
    impl_->Build(target, template_reference, correspondences);
  } catch (const internal::StaleSetupCache& stale) {
    const std::uint64_t key = impl_->cache_key;
    fresh(true);
    impl_->cache_key = key;
    impl_->summary.setup_cache_note =
        options.setup_cache.string() + ": " + stale.why + ", set up afresh";
    impl_->Build(target, template_reference, correspondences);
  }
  const bool from_cache = impl_->cache.has_value();
  if (!from_cache) {
    impl_->summary.frame_threads = impl_->num_threads;
    if (options.method == RetargetMethod::kFast && options.num_threads == 0 &&
        impl_->num_threads > 1)
      ChooseThreads(template_reference.V);
  }
  impl_->summary.setup_seconds = Seconds(start);
  if (!from_cache && options.method == RetargetMethod::kFast && !options.setup_cache.empty())
    impl_->WriteSetupCache();
}

// A whole frame (the reference pose) timed on all cores and on one; the
// faster is kept. The parallel parts split the work the same way whatever
// the thread count, so the result does not depend on the choice.
void Retargeter::ChooseThreads(const Vertices& reference_pose) {
  constexpr int kTimingRuns = 3;
  Impl& impl = *impl_;
  const int all = impl.num_threads;
  Vertices out;
  const Eigen::Vector3d no_displacement = Eigen::Vector3d::Zero();
  auto frame = [&] { Deform(reference_pose, &out, no_displacement); };
  const double all_ms = FastestMilliseconds(kTimingRuns, frame);
  impl.SetThreads(1);
  const double one_ms = FastestMilliseconds(kTimingRuns, frame);
  if (all_ms < one_ms) impl.SetThreads(all);
  Reset();
  impl.summary.frame_threads = impl.num_threads;
  char text[96];
  std::snprintf(text, sizeof text, "; threads: a frame on %d %.1f ms vs on 1 %.1f ms", all, all_ms,
                one_ms);
  impl.summary.frame_strategy +=
      " on " + std::to_string(impl.num_threads) + (impl.num_threads == 1 ? " thread" : " threads");
  impl.summary.frame_strategy_reason += text;
}

Retargeter::~Retargeter() = default;
Retargeter::Retargeter(Retargeter&&) noexcept = default;
Retargeter& Retargeter::operator=(Retargeter&&) noexcept = default;

void Retargeter::Deform(const Vertices& posed_template, Vertices* target_vertices,
                        const std::optional<Eigen::Vector3d>& root_displacement) {
  Impl& impl = *impl_;
  if (posed_template.rows() != impl.num_template_vertices) {
    throw InputError("posed template has " + std::to_string(posed_template.rows()) +
                     " vertices, the template reference " +
                     std::to_string(impl.num_template_vertices));
  }
  if (!posed_template.allFinite()) throw InputError("posed template has non-finite coordinates");
  if (impl.options.translation == TranslationMode::kRoot && !impl.attach && !root_displacement) {
    throw InputError("translation mode 'root' needs the root displacement of every frame");
  }
  auto lap = Clock::now();
  auto milliseconds_since_lap = [&lap]() {
    const auto now = Clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - lap).count();
    lap = now;
    return ms;
  };
  const bool fast = impl.options.method == RetargetMethod::kFast;
  impl.timings.poisson_solves = fast && impl.use_float_poisson ? 0 : 1;
  impl.MarkerRotations(posed_template);
  impl.timings.rotations_ms = milliseconds_since_lap();
  fast ? impl.HarmonicFieldFast() : impl.HarmonicFieldDirect();
  impl.timings.harmonic_ms = milliseconds_since_lap();
  if (fast && impl.use_basis) {
    impl.AssembleDifferentialsFloat();
  } else {
    impl.AssembleDifferentials();
  }
  if (impl.attach) impl.AddAttachments();
  impl.timings.assembly_ms = milliseconds_since_lap();
  if (fast && impl.use_float_poisson) {
    impl.PoissonFast();
  } else {
    impl.PoissonDirect();
  }
  impl.timings.poisson_ms = milliseconds_since_lap();
  impl.Output(posed_template, root_displacement, target_vertices);
  impl.timings.output_ms = milliseconds_since_lap();
}

Vertices Retargeter::Deform(const Vertices& posed_template) {
  Vertices out;
  Deform(posed_template, &out);
  return out;
}

void Retargeter::Reset() {
  impl_->has_previous = false;
  for (size_t k = 0; k < impl_->poisson_free.size(); ++k)
    impl_->poisson_state.row(k) = impl_->target_rest.row(impl_->poisson_free[k]);
}

const RetargetSetupSummary& Retargeter::setup_summary() const { return impl_->summary; }
const RetargetOptions& Retargeter::options() const { return impl_->options; }
const RetargetFrameTimings& Retargeter::last_frame_timings() const { return impl_->timings; }

}  // namespace scanimate::retarget
