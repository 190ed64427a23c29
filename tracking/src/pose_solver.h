#pragma once
// One frame's pose fit: rounds of (render the model, match the contours,
// solve the silhouette energy with Ceres), over a chosen subset of the
// degrees of freedom, with joint limits and an optional prior.
#include <chrono>
#include <vector>

#include "scanimate/tracking/template_body.h"
#include "silhouette_energy.h"

namespace scanimate::tracking::internal {

struct SolveStage {
  std::vector<int> free_bones;  // bones whose degrees of freedom move; empty: all
  int rounds = 1;               // contour matchings
  int iterations = 5;           // solver iterations per round
};

struct PosePrior {
  bool active = false;
  PoseVector mean = PoseVector::Zero();
  PoseVector inverse_sigma = PoseVector::Zero();  // per degree of freedom
};

struct SolveResult {
  double cost = 0.0;
  int iterations = 0;
  bool out_of_time = false;
};

class PoseSolver {
 public:
  PoseSolver(const TemplateBody& body, int points_per_segment, const EnergyWeights& weights,
             double robust_px);

  const TemplateBody& body() const { return body_; }
  // Weight of the neutral-angle prior on poorly observed degrees of freedom
  // (0: off).
  void set_rest_prior_weight(double weight) { rest_prior_weight_ = weight; }
  // Threads for the per-view work (model rasterisation, contour matching,
  // residuals).
  void set_threads(int threads) { threads_ = threads; }

  // Refines *pose (within the joint limits) on the views, stage by stage.
  // Stops early past `deadline` (when has_deadline).
  SolveResult Solve(const std::vector<const ViewFrame*>& views,
                    const std::vector<SolveStage>& stages, const PosePrior& prior,
                    bool has_deadline, std::chrono::steady_clock::time_point deadline,
                    PoseVector* pose) const;

  // The posed template and its world normals.
  Mesh PosedMesh(const PoseVector& pose) const;
  Vertices PosedNormals(const PoseVector& pose) const;
  // Per view, the overlap of the posed template with its silhouette.
  std::vector<double> Overlaps(const std::vector<const ViewFrame*>& views,
                               const PoseVector& pose) const;

 private:
  const TemplateBody& body_;
  std::vector<int> inside_;
  Vertices bone_normals_;
  EnergyWeights weights_;
  double robust_px_;
  PoseVector rest_inverse_sigma_;
  double rest_prior_weight_ = 1.0;
  int threads_ = 1;
};

}  // namespace scanimate::tracking::internal
