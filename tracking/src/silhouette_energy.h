#pragma once
// The two-sided silhouette energy (docs/tracking.md "Energy"):
//  - inside: every model point (a subsample of the template's vertices)
//    projects inside every used silhouette; its residual is the distance
//    transform of the silhouette's outside at its projection (0 inside, no
//    cost outside the image: the view does not see it there);
//  - contour: each contour sample of a silhouette is explained by the
//    nearest point of the model's projected outline (a rim vertex that is on
//    the boundary of the model's own silhouette), matched once per round.
// Residuals are in full-resolution pixels; the Jacobians are exact (the
// pose's by hand, the shape's through Jets) and pass ceres::GradientChecker
// (tests/tracking/pose_solver_test.cc).
#include <utility>
#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "scanimate/tracking/template_body.h"
#include "silhouette_views.h"

namespace scanimate::tracking::internal {

// A contour sample of one view matched to a template vertex.
struct ContourMatch {
  int view = 0;  // index into the cost's views
  int vertex = 0;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();  // the contour sample (pixels)
  double weight = 1.0;                               // robust weight, fixed for the round
};

struct EnergyWeights {
  double inside = 1.0;   // per view: mean squared outside distance of the model points
  double contour = 1.0;  // per view: mean squared distance of contour samples to the outline
};

// About `per_segment` vertices of every segment, spread over it.
std::vector<int> SubsampleVertices(const TemplateBody& body, int per_segment);

// Outward unit normals of the template's vertices in their bone frames.
Vertices BoneFrameNormals(const TemplateBody& body);

// Residuals shared by the pose and the shape costs; one per inside point and
// view, two per contour match.
int NumSilhouetteResiduals(int views, int inside_points, int matches);

// One frame's terms: the used views, the model points that must project
// inside them, the contour matches of this round, the weights.
struct SilhouetteTerms {
  std::vector<const ViewFrame*> views;
  std::vector<int> inside_vertices;
  std::vector<ContourMatch> matches;
  EnergyWeights weights;
  int threads = 1;  // the residuals of the views are filled in parallel
};

// What the pose and the shape costs share: the terms and the residual count.
class SilhouetteCostBase : public ceres::CostFunction {
 protected:
  SilhouetteCostBase(const TemplateBody& body, SilhouetteTerms terms,
                     const std::vector<int>& parameter_block_sizes);

  const TemplateBody& body_;
  SilhouetteTerms terms_;
  std::vector<int> active_;  // inside vertices, then the matched vertices
};

// The energy of one frame as a function of the 39 pose parameters.
class PoseSilhouetteCost : public SilhouetteCostBase {
 public:
  PoseSilhouetteCost(const TemplateBody& body, SilhouetteTerms terms)
      : SilhouetteCostBase(body, std::move(terms), {kNumDofs}) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  // The last residuals evaluated without a Jacobian, and their pose: with
  // bounds, Ceres's projected line search evaluates the cost at the step
  // that its candidate evaluation then repeats (the same parameters to the
  // bit), which is answered from here. Ceres evaluates a cost from one
  // thread at a time (the solver's num_threads is 1).
  mutable PoseVector cached_pose_ = PoseVector::Zero();
  mutable std::vector<double> cached_residuals_;
};

// Shape parameters: a length and a girth scale per bone, left and right
// shared: pelvis, abdomen, chest, head, upper arm, forearm, hand, thigh,
// shank, foot.
inline constexpr int kNumShapeBones = 10;
inline constexpr int kNumShapeParameters = 2 * kNumShapeBones;  // lengths, then girths
// The shape parameter (0..9) of a bone.
int ShapeBoneOf(int bone);

// The energy of one frame as a function of its pose (39) and the shared
// shape scales (kNumShapeParameters, relative to the body's built shape).
class ShapeSilhouetteCost : public SilhouetteCostBase {
 public:
  ShapeSilhouetteCost(const TemplateBody& body, SilhouetteTerms terms)
      : SilhouetteCostBase(body, std::move(terms), {kNumDofs, kNumShapeParameters}) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
};

// Per-bone scale arrays (kNumBones) from the shared shape parameters.
void ExpandShapeScales(const double* shape, double* length_scale, double* girth_scale);

// The model's own silhouettes and outline at a posed state.
struct ModelViews {
  std::vector<cv::Mat> low_masks;  // per view, 0/1 at the view's overlap scale (empty: unused)
  // Per view, every vertex's pixel (full resolution) and whether it is in
  // front of the camera.
  std::vector<std::vector<Eigen::Vector2d>> pixels;
  std::vector<std::vector<char>> in_front;
};

// Rasterises the posed template (V #V by 3) into every used view at its
// overlap scale, the views on `threads` threads.
ModelViews RenderModel(const Mesh& posed, const std::vector<const ViewFrame*>& views,
                       int threads = 1);

// Intersection over union of the model's and the view's low-resolution masks.
double MaskOverlap(const cv::Mat& model, const cv::Mat& silhouette);

// Matches every contour sample of every view to the nearest rim vertex of
// the posed template (V #V by 3, normals #V by 3 world).
std::vector<ContourMatch> MatchContours(const Vertices& posed, const Vertices& normals,
                                        const ModelViews& model,
                                        const std::vector<const ViewFrame*>& views,
                                        double robust_px, int threads = 1);

}  // namespace scanimate::tracking::internal
