#pragma once
// Motion transfer from a template onto a target scan: de Aguiar et al. 2007,
// section 4 (see DESIGN.md "Retargeting").
//
//   Retargeter retargeter(target, template_reference, correspondences, options);
//   for each frame: retargeter.Deform(posed_template_vertices, &target_vertices);
//
// Construction factors every matrix once (per target and marker set); Deform
// reuses them and allocates nothing beyond what it returns.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::retarget {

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

// How the paper's method places each component (its reconstruction fixes
// shape only up to a translation). Not used with PositionConstraints::kMarkers,
// whose attachments place every component.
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

// Beyond the paper: soft position constraints at the marked scan triangles.
enum class PositionConstraints {
  // The paper's method: the Poisson solve reconstructs the shape from the
  // transferred rotations alone; limbs end where the rotations put them.
  kNone,
  // Each marked scan triangle's vertices are softly attached to where its
  // template triangle's rigid motion takes them (extra diagonal weights at
  // those vertices and matching right-hand-side terms in the Poisson system,
  // still factored once). The translation fix (TranslationMode) is then not
  // needed: the constraints place the body, and the per-component shift is
  // skipped for every component that has markers (see docs/retarget.md).
  kMarkers,
};

struct RetargetOptions {
  static constexpr int kMaxThreads = 256;
  static constexpr double kMaxBodyScale = 1000;
  // constraint_weight above this is refused: the constrained rows would
  // swamp the Laplacian and the float factor's accuracy with it.
  static constexpr double kMaxConstraintWeight = 1e6;
  RetargetMethod method = RetargetMethod::kFast;
  FillReducingOrdering ordering = FillReducingOrdering::kAuto;
  TranslationMode translation = TranslationMode::kMarkerCentroid;
  // Target displacement = body_scale * template displacement. 0 means
  // automatic: target bounding-box diagonal / template bounding-box diagonal
  // (the target's without its fixed components).
  double body_scale = 0;
  PositionConstraints constraints = PositionConstraints::kMarkers;
  // Weight of each constrained vertex's attachment, relative to the mean
  // diagonal entry of the target's Laplacian (so it does not depend on the
  // mesh's size or resolution). Must be positive and at most
  // kMaxConstraintWeight; ignored with PositionConstraints::kNone.
  double constraint_weight = 1.0;
  // Threads for the fast method's per-frame work; 0 = all cores or one,
  // whichever runs a frame faster at set-up (RetargetSetupSummary says); at most
  // kMaxThreads (a thread per core of any studio machine; far more only
  // exhausts the process: 100000 once hung).
  int num_threads = 0;
  // Fast method: the largest vertex error the single-precision Poisson solve
  // may leave, as a fraction of the target's bounding-box diagonal. The float
  // solve's relative error is measured once at set-up; a frame whose
  // correction is large enough to exceed this takes refinement steps.
  double fast_tolerance = 1e-6;
  int max_refinement_steps = 3;
  // Fast method: a file keeping what set-up computes that takes time (the
  // harmonic basis, the single-precision Poisson factor, the per-frame
  // strategy and threads chosen by timing) for exactly these meshes,
  // correspondences, options and cores. When it holds them set-up reads it
  // instead (a restarted daemon is back within a second); otherwise set-up
  // runs and writes it. A damaged or stale file is set up afresh and
  // replaced. Empty: none. docs/retarget.md "Set-up cache".
  std::filesystem::path setup_cache;

  bool IsValid(std::string* why) const;
};

// Figures about the precomputation, for logs and benchmarks.
struct RetargetSetupSummary {
  int target_vertices = 0;
  int target_triangles = 0;
  int markers = 0;
  int constrained_vertices = 0;
  // Components kept at rest (Correspondences::fixed_components) and their
  // vertices: in neither system, left at their rest positions every frame.
  int fixed_components = 0;
  int fixed_vertices = 0;
  std::string ordering;          // "AMD" or "METIS" as selected
  std::string orderings_tried;   // each ordering analysed with its factor's nonzeros
  double factor_nonzeros = 0;    // of the Poisson factor
  double factor_seconds = 0;     // analysis + numeric factorisation, both systems
  double basis_seconds = 0;      // fast method: harmonic basis
  bool harmonic_basis = false;   // fast method: basis used (else 4-column solves)
  double float_solve_error = 0;  // fast method: measured relative error of one float solve
  double body_scale = 0;
  // Position constraints: vertices attached and their weight (absolute, on
  // the Laplacian's scale); 0 with PositionConstraints::kNone.
  int attached_vertices = 0;
  double constraint_weight = 0;
  // What Deform does per frame and why: for the fast method, the candidates
  // timed at set-up with their times.
  std::string frame_strategy;
  std::string frame_strategy_reason;
  // Threads Deform runs on (fast method): with num_threads 0, a whole frame
  // timed on all cores and on one, the faster kept (on a loaded machine, or
  // beside a tracker on two cores, one thread often wins).
  int frame_threads = 1;
  double setup_seconds = 0;  // the whole construction
  // What became of RetargetOptions::setup_cache: "read from FILE", or why it
  // was not and whether it was written; empty without one.
  std::string setup_cache_note;
  bool setup_from_cache = false;  // nothing factorised or timed: factor_seconds is bookkeeping
  std::string warnings;           // mesh problems found (degenerate triangles, ...)
};

// Where the last Deform call spent its time, for logs and benchmarks.
struct RetargetFrameTimings {
  double rotations_ms = 0;  // marker rotations and quaternion signs
  double harmonic_ms = 0;   // the four quaternion fields on the target
  double assembly_ms = 0;   // per-triangle rotations and U_reduced
  double poisson_ms = 0;    // the Laplacian solve(s), with residuals
  double output_ms = 0;     // translation and output
  int poisson_solves = 0;   // fast method: 1 + refinement steps
};

class Retargeter {
 public:
  // target: the scan (V #Vt by 3, F #Ft by 3); template_reference: the template
  // in its reference pose, roughly aligned with the target's. Components of
  // the target listed in correspondences.fixed_components stay at rest in
  // every frame (both methods; nothing is factored per frame). Throws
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
  const RetargetFrameTimings& last_frame_timings() const;
  const RetargetOptions& options() const;

 private:
  void ChooseThreads(const Vertices& reference_pose);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::retarget
