#include "pose_fit.h"

#include <limits>

#include <ceres/ceres.h>

namespace scanimate::sim::internal {
using tracking::BodyShape;
using tracking::ComputeBoneOffsets;
using tracking::ComputeEndOffsets;
using tracking::ComputeWorldFromBone;
using tracking::FirstDof;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::NumDofs;
using tracking::PoseVector;
using tracking::RigidTransform;
using tracking::Skeleton;

namespace {

struct FitCost {
  const PoseFitter* fitter;

  template <typename T>
  bool operator()(const T* b0, const T* b1, const T* b2, const T* b3, const T* b4, const T* b5,
                  const T* b6, const T* b7, const T* b8, const T* b9, const T* b10, const T* b11,
                  const T* b12, const T* b13, const T* b14, const T* b15, T* residuals) const {
    const T* blocks[kNumBones] = {b0, b1, b2,  b3,  b4,  b5,  b6,  b7,
                                  b8, b9, b10, b11, b12, b13, b14, b15};
    T pose[kNumDofs];
    for (int bone = 0; bone < kNumBones; ++bone) {
      for (int k = 0; k < NumDofs(bone); ++k) pose[FirstDof(bone) + k] = blocks[bone][k];
    }
    std::array<Eigen::Matrix<T, 3, 1>, kNumBones> offsets;
    for (int bone = 0; bone < kNumBones; ++bone) offsets[bone] = fitter->offsets()[bone].cast<T>();
    std::array<RigidTransform<T>, kNumBones> world;
    ComputeWorldFromBone<T>(offsets, pose, &world);
    std::array<Eigen::Matrix<T, 3, 1>, kNumPoints> points;
    for (int bone = 0; bone < kNumBones; ++bone) {
      points[bone] = world[bone].translation;
      points[kNumBones + bone] = world[bone] * fitter->end_offsets()[bone].cast<T>();
    }
    T* r = residuals;
    for (const PositionTerm& term : fitter->positions) {
      const Eigen::Matrix<T, 3, 1> e =
          (points[term.point] - term.target.cast<T>()) * T(term.weight);
      for (int k = 0; k < 3; ++k) *r++ = e[k];
    }
    for (const DirectionTerm& term : fitter->directions) {
      const Eigen::Matrix<T, 3, 1> v = points[term.to] - points[term.from];
      const T norm = v.norm();
      const Eigen::Matrix<T, 3, 1> e = (v / norm - term.target.cast<T>()) * T(term.weight);
      for (int k = 0; k < 3; ++k) *r++ = e[k];
    }
    for (const AxisTerm& term : fitter->axes) {
      const Eigen::Matrix<T, 3, 1> e =
          (world[term.bone].rotation * term.axis.cast<T>() - term.target.cast<T>()) *
          T(term.weight);
      for (int k = 0; k < 3; ++k) *r++ = e[k];
    }
    for (int d = 0; d < kNumDofs; ++d)
      *r++ = (pose[d] - T(fitter->prior[d])) * T(fitter->prior_weight[d]);
    return true;
  }
};

}  // namespace

PoseFitter::PoseFitter(const BodyShape& shape)
    : offsets_(ComputeBoneOffsets(shape)), end_offsets_(ComputeEndOffsets(shape)) {
  lower.setConstant(-std::numeric_limits<double>::infinity());
  upper.setConstant(std::numeric_limits<double>::infinity());
}

double PoseFitter::Fit(PoseVector* pose) const {
  for (int d = 0; d < kNumDofs; ++d) (*pose)[d] = std::clamp((*pose)[d], lower[d], upper[d]);
  const int num_residuals =
      3 * static_cast<int>(positions.size() + directions.size() + axes.size()) + kNumDofs;
  auto* cost =
      new ceres::AutoDiffCostFunction<FitCost, ceres::DYNAMIC, 6, 3, 3, 3, 3, 1, 2, 3, 1, 2, 3, 1,
                                      2, 3, 1, 2>(new FitCost{this}, num_residuals);
  ceres::Problem problem;
  std::vector<double*> blocks;
  blocks.reserve(kNumBones);
  for (int bone = 0; bone < kNumBones; ++bone) blocks.push_back(pose->data() + FirstDof(bone));
  problem.AddResidualBlock(cost, nullptr, blocks);
  for (int bone = 0; bone < kNumBones; ++bone) {
    if (fixed[bone]) {
      problem.SetParameterBlockConstant(blocks[bone]);
      continue;
    }
    for (int k = 0; k < NumDofs(bone); ++k) {
      const int d = FirstDof(bone) + k;
      if (std::isfinite(lower[d])) problem.SetParameterLowerBound(blocks[bone], k, lower[d]);
      if (std::isfinite(upper[d])) problem.SetParameterUpperBound(blocks[bone], k, upper[d]);
    }
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 10;
  options.function_tolerance = 1e-6;
  options.gradient_tolerance = 1e-10;
  options.parameter_tolerance = 1e-8;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary.final_cost;
}

std::array<Eigen::Vector3d, kNumPoints> SkeletonPoints(const Skeleton& skeleton,
                                                       const PoseVector& pose) {
  const auto world = skeleton.WorldFromBone(pose);
  std::array<Eigen::Vector3d, kNumPoints> points;
  for (int bone = 0; bone < kNumBones; ++bone) {
    points[bone] = world[bone].translation;
    points[kNumBones + bone] = world[bone] * skeleton.end_offsets()[bone];
  }
  return points;
}

}  // namespace scanimate::sim::internal
