#include "pose_solver.h"

#include <cmath>
#include <string_view>

#include <ceres/manifold.h>
#include <ceres/normal_prior.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

namespace scanimate::tracking::internal {
namespace {

class DeadlineCallback : public ceres::IterationCallback {
 public:
  explicit DeadlineCallback(std::chrono::steady_clock::time_point deadline) : deadline_(deadline) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (std::chrono::steady_clock::now() < deadline_) return ceres::SOLVER_CONTINUE;
    out_of_time = true;
    return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
  }
  bool out_of_time = false;

 private:
  std::chrono::steady_clock::time_point deadline_;
};

}  // namespace

PoseSolver::PoseSolver(const TemplateBody& body, int points_per_segment,
                       const EnergyWeights& weights, double robust_px)
    : body_(body),
      inside_(SubsampleVertices(body, points_per_segment)),
      bone_normals_(BoneFrameNormals(body)),
      weights_(weights),
      robust_px_(robust_px) {
  // What silhouettes barely see: twists about a limb's own axis, the head's
  // turn and nod, sideways bends of the wrists and ankles. A weak pull
  // towards the neutral angle keeps them from wandering (measured: without
  // it the first frame of the walk fits the neck 39 degrees turned and the
  // pelvis 20 degrees off, the spine twisted back).
  rest_inverse_sigma_.setZero();
  const auto& dofs = Dofs();
  for (int d = 0; d < kNumDofs; ++d) {
    const std::string_view name = dofs[d].name;
    if (name.ends_with("_twist") || name.ends_with("_deviation") || name.ends_with("_inversion"))
      rest_inverse_sigma_[d] = 1.0 / 0.3;
    if (name.starts_with("neck_")) rest_inverse_sigma_[d] = 1.0 / 0.3;
  }
}

Mesh PoseSolver::PosedMesh(const PoseVector& pose) const {
  return Mesh{body_.Pose(pose), body_.zero_pose_mesh().F};
}

Vertices PoseSolver::PosedNormals(const PoseVector& pose) const {
  const auto world_from_bone = body_.skeleton().WorldFromBone(pose);
  Vertices normals(bone_normals_.rows(), 3);
  for (int v = 0; v < normals.rows(); ++v) {
    normals.row(v) =
        (world_from_bone[body_.vertex_bone()[v]].rotation * bone_normals_.row(v).transpose())
            .transpose();
  }
  return normals;
}

std::vector<double> PoseSolver::Overlaps(const std::vector<const ViewFrame*>& views,
                                         const PoseVector& pose) const {
  const ModelViews model = RenderModel(PosedMesh(pose), views, threads_);
  std::vector<double> overlaps(views.size(), 0.0);
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (views[i]->used()) overlaps[i] = MaskOverlap(model.low_masks[i], views[i]->low_mask());
  }
  return overlaps;
}

SolveResult PoseSolver::Solve(const std::vector<const ViewFrame*>& views,
                              const std::vector<SolveStage>& stages, const PosePrior& prior,
                              bool has_deadline, std::chrono::steady_clock::time_point deadline,
                              PoseVector* pose) const {
  SolveResult result;
  *pose = ClampToLimits(*pose);
  const auto& dofs = Dofs();
  for (const SolveStage& stage : stages) {
    std::vector<int> fixed;
    if (!stage.free_bones.empty()) {
      std::vector<bool> moves(kNumDofs, false);
      for (int bone : stage.free_bones) {
        for (int d = FirstDof(bone); d < FirstDof(bone) + NumDofs(bone); ++d) moves[d] = true;
      }
      for (int d = 0; d < kNumDofs; ++d) {
        if (!moves[d]) fixed.push_back(d);
      }
    }
    for (int round = 0; round < stage.rounds; ++round) {
      if (has_deadline && std::chrono::steady_clock::now() >= deadline) {
        result.out_of_time = true;
        return result;
      }
      const Mesh posed = PosedMesh(*pose);
      const ModelViews model = RenderModel(posed, views, threads_);
      std::vector<ContourMatch> matches =
          MatchContours(posed.V, PosedNormals(*pose), model, views, robust_px_, threads_);

      ceres::Problem::Options problem_options;
      ceres::Problem problem(problem_options);
      problem.AddResidualBlock(
          new PoseSilhouetteCost(body_, {views, inside_, std::move(matches), weights_, threads_}),
          nullptr, pose->data());
      if (prior.active) {
        const Eigen::MatrixXd A = prior.inverse_sigma.asDiagonal();
        const Eigen::VectorXd b = prior.mean;
        problem.AddResidualBlock(new ceres::NormalPrior(A, b), nullptr, pose->data());
      }
      if (rest_prior_weight_ > 0.0) {
        const Eigen::MatrixXd A =
            (rest_inverse_sigma_ * std::sqrt(rest_prior_weight_)).asDiagonal();
        const Eigen::VectorXd b = Eigen::VectorXd::Zero(kNumDofs);
        problem.AddResidualBlock(new ceres::NormalPrior(A, b), nullptr, pose->data());
      }
      for (int d = 0; d < kNumDofs; ++d) {
        if (std::isfinite(dofs[d].lower))
          problem.SetParameterLowerBound(pose->data(), d, dofs[d].lower);
        if (std::isfinite(dofs[d].upper))
          problem.SetParameterUpperBound(pose->data(), d, dofs[d].upper);
      }
      if (!fixed.empty())
        problem.SetManifold(pose->data(), new ceres::SubsetManifold(kNumDofs, fixed));

      ceres::Solver::Options options;
      options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
      options.max_num_iterations = stage.iterations;
      options.logging_type = ceres::SILENT;
      options.minimizer_progress_to_stdout = false;
      options.num_threads = 1;
      // With bounds, every step goes through Ceres's projected Armijo line
      // search. Its default cubic interpolation evaluates the gradient (the
      // whole Jacobian) at the full step, and its backtracking took 3-6 cost
      // evaluations per iteration on the walks; evaluating the full step
      // only (quadratic: the cost alone), which the candidate's evaluation
      // then repeats (answered from PoseSilhouetteCost's cache), leaves the
      // trust region to shorten bad steps: the same joint error within
      // 1 mm (docs/tracking.md).
      options.line_search_interpolation_type = ceres::QUADRATIC;
      options.max_num_line_search_step_size_iterations = 1;
      DeadlineCallback callback(deadline);
      if (has_deadline) options.callbacks.push_back(&callback);
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      result.iterations += static_cast<int>(summary.iterations.size()) - 1;
      result.cost = summary.final_cost;
      if (callback.out_of_time) {
        result.out_of_time = true;
        return result;
      }
    }
  }
  return result;
}

}  // namespace scanimate::tracking::internal
