#pragma once
// Motion transfer from a template onto a target scan: de Aguiar et al. 2007,
// section 4 (see DESIGN.md "Retargeting").
//
//   Retargeter retargeter(target, template_reference, correspondences, options);
//   for each frame: retargeter.Deform(posed_template_vertices, &target_vertices);
//
// Construction factors every matrix once (per target and marker set); Deform
// reuses them and allocates nothing beyond what it returns.
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate {

enum class RetargetMethod {
  // The paper's direct method: per frame, a 4-right-hand-side harmonic solve
  // and a 3-right-hand-side Poisson solve with the double CHOLMOD factors.
  kDirect,
  // The same result faster: a precomputed per-marker harmonic basis (one
  // dense product per frame) and the Poisson solve as a correction from the
  // previous frame through a single-precision copy of the factor, with
  // residuals in double, on every core.
  kFast,
};

enum class FillReducingOrdering {
  kAuto,  // try AMD and METIS, keep the one with the smaller factor
  kAmd,
  kMetis,
};

enum class TranslationMode {
  // Each target component follows the displacement of the centroid of the
  // template triangles that its markers correspond to, scaled by body_scale.
  kMarkerCentroid,
  // Like kMarkerCentroid, but with the displacement given per frame (the
  // template's root joint, where a skeleton is known).
  kRoot,
  // The target keeps its rest position (only the rotations are transferred).
  kNone,
};

struct RetargetOptions {
  RetargetMethod method = RetargetMethod::kFast;
  FillReducingOrdering ordering = FillReducingOrdering::kAuto;
  TranslationMode translation = TranslationMode::kMarkerCentroid;
  // Target displacement = body_scale * template displacement. 0 means
  // automatic: target bounding-box diagonal / template bounding-box diagonal.
  double body_scale = 0;
  // Threads for the fast method's per-frame work; 0 = all cores.
  int num_threads = 0;
  // Fast method: extra refinement steps are taken while the correction moved
  // some vertex by more than this fraction of the bounding-box diagonal
  // (a float solve is accurate relative to the size of its correction).
  double refine_above_relative_step = 1e-3;
  int max_refinement_steps = 3;

  bool IsValid(std::string* why) const;
};

// Figures about the precomputation, for logs and benchmarks.
struct RetargetSetupSummary {
  int target_vertices = 0;
  int target_triangles = 0;
  int markers = 0;
  int constrained_vertices = 0;
  std::string ordering;        // "AMD" or "METIS" as selected
  double factor_nonzeros = 0;  // of the Poisson factor
  double factor_seconds = 0;   // analysis + numeric factorisation, both systems
  double basis_seconds = 0;    // fast method: harmonic basis
  double body_scale = 0;
  std::string warnings;  // mesh problems found (degenerate triangles, ...)
};

class Retargeter {
 public:
  // target: the scan (V #Vt by 3, F #Ft by 3); template_reference: the template
  // in its reference pose, roughly aligned with the target's. Throws
  // InputError when the options are invalid or the correspondences do not fit
  // the meshes (see ValidateCorrespondences).
  Retargeter(const Mesh& target, const Mesh& template_reference,
             const Correspondences& correspondences, const RetargetOptions& options = {});
  ~Retargeter();
  Retargeter(Retargeter&&) noexcept;
  Retargeter& operator=(Retargeter&&) noexcept;

  // posed_template: #V by 3, same connectivity as the template reference.
  // root_displacement: required with TranslationMode::kRoot, ignored otherwise.
  // Writes the deformed target (#Vt by 3) into *target_vertices, resized
  // only when its size differs. Quaternion signs are kept consistent with the
  // previous call's (frames are expected in order; Reset() starts afresh).
  void Deform(const Vertices& posed_template, Vertices* target_vertices,
              const std::optional<Eigen::Vector3d>& root_displacement = std::nullopt);
  Vertices Deform(const Vertices& posed_template);

  // Forgets the previous frame (sign history and the fast method's warm start).
  void Reset();

  const RetargetSetupSummary& setup_summary() const;
  const RetargetOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate
