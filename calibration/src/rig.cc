#include "scanimate/calibration/rig.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <set>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>

#include "pnp.h"
#include "scanimate/core/error.h"
#include "stats.h"

namespace scanimate::calibration {
namespace {

using internal::MakeCamera;
using internal::MeanViewError;
using internal::SolvePnp;

using Pose = Eigen::Isometry3d;

// A board corner seen by a camera: x = K distort(cam_from_world * world_from_board * X).
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector3d& corner, const Eigen::Vector2d& observed)
      : corner_(corner), observed_(observed) {}

  // camera: angle-axis and translation of cam_from_world; intrinsics: fx fy
  // cx cy k1 k2 p1 p2 k3; board: angle-axis and translation of world_from_board.
  template <typename T>
  bool operator()(const T* camera, const T* intrinsics, const T* board, T* residual) const {
    const T corner[3] = {T(corner_.x()), T(corner_.y()), T(corner_.z())};
    T world[3], cam[3];
    ceres::AngleAxisRotatePoint(board, corner, world);
    for (int i = 0; i < 3; ++i) world[i] += board[3 + i];
    ceres::AngleAxisRotatePoint(camera, world, cam);
    for (int i = 0; i < 3; ++i) cam[i] += camera[3 + i];
    const T x = cam[0] / cam[2], y = cam[1] / cam[2];
    const T r2 = x * x + y * y;
    const T& k1 = intrinsics[4];
    const T& k2 = intrinsics[5];
    const T& p1 = intrinsics[6];
    const T& p2 = intrinsics[7];
    const T& k3 = intrinsics[8];
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
    residual[0] = intrinsics[0] * xd + intrinsics[2] - T(observed_.x());
    residual[1] = intrinsics[1] * yd + intrinsics[3] - T(observed_.y());
    return true;
  }

 private:
  Eigen::Vector3d corner_;
  Eigen::Vector2d observed_;
};

std::array<double, 6> ToParameters(const Pose& pose) {
  const Eigen::AngleAxisd aa(pose.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  return {
      r.x(), r.y(), r.z(), pose.translation().x(), pose.translation().y(), pose.translation().z()};
}

Pose FromParameters(const std::array<double, 6>& p) {
  Pose pose = Pose::Identity();
  const Eigen::Vector3d r(p[0], p[1], p[2]);
  const double angle = r.norm();
  if (angle > 1e-300) pose.linear() = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return pose;
}

std::array<double, 9> ToParameters(const CameraIntrinsics& in) {
  return {in.fx,
          in.fy,
          in.cx,
          in.cy,
          in.distortion[0],
          in.distortion[1],
          in.distortion[2],
          in.distortion[3],
          in.distortion[4]};
}

struct Observation {
  int camera = 0;
  std::int64_t frame = 0;
  const BoardView* view = nullptr;
  Pose cam_from_board;
};

std::string Format(const char* format, double a, double b, int n) {
  char text[160];
  std::snprintf(text, sizeof text, format, a, b, n);
  return text;
}

}  // namespace

bool RigOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "RigOptions: " + reason;
    return false;
  };
  if (!(huber_px > 0)) return fail("huber_px must be positive");
  if (max_iterations < 1) return fail("max_iterations must be positive");
  if (!(outlier_view_px > 0)) return fail("outlier_view_px must be positive");
  if (min_shared_views < 1) return fail("min_shared_views must be positive");
  return true;
}

RigResult CalibrateRig(const std::vector<std::string>& names,
                       const std::vector<CameraIntrinsics>& intrinsics,
                       const std::vector<std::vector<BoardView>>& views, const BoardSpec& board,
                       const RigOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (!board.IsValid(&why)) throw InputError(why);
  const int n = static_cast<int>(names.size());
  if (n < 2 || intrinsics.size() != names.size() || views.size() != names.size()) {
    throw std::invalid_argument(
        "CalibrateRig: names, intrinsics and views must be as many, at least 2");
  }
  // Every accepted view's board pose from its camera alone.
  std::vector<Observation> observations;
  std::vector<std::map<std::int64_t, std::size_t>> by_frame(n);
  for (int c = 0; c < n; ++c) {
    for (const BoardView& view : views[c]) {
      if (!view.detection.accepted) continue;
      const std::optional<Pose> pose = SolvePnp(intrinsics[c], view, board);
      if (!pose || MeanViewError(intrinsics[c], *pose, view, board) > 20) continue;
      by_frame[c][view.frame_index] = observations.size();
      observations.push_back({c, view.frame_index, &view, *pose});
    }
    if (by_frame[c].empty()) {
      std::size_t refused = 0;
      for (const BoardView& view : views[c]) refused += view.detection.accepted ? 0 : 1;
      throw InputError("camera '" + names[c] + "' never sees the board (" +
                       std::to_string(views[c].size()) + " frames, " + std::to_string(refused) +
                       " refused): it cannot be placed");
    }
  }
  // Pairwise relative poses: the shared view whose cam_b_from_cam_a explains
  // the other shared views best.
  struct Edge {
    int shared = 0;
    Pose b_from_a;
  };
  std::vector<std::vector<Edge>> edges(n, std::vector<Edge>(n));
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      std::vector<std::int64_t> shared;
      for (const auto& [frame, index] : by_frame[a]) {
        if (by_frame[b].count(frame) != 0) shared.push_back(frame);
      }
      edges[a][b].shared = static_cast<int>(shared.size());
      if (static_cast<int>(shared.size()) < options.min_shared_views) continue;
      const std::size_t step = std::max<std::size_t>(1, shared.size() / 15);
      double best = 1e300;
      for (std::size_t i = 0; i < shared.size(); i += step) {
        const Observation& oa = observations[by_frame[a][shared[i]]];
        const Observation& ob = observations[by_frame[b][shared[i]]];
        const Pose candidate = ob.cam_from_board * oa.cam_from_board.inverse();
        std::vector<double> errors;
        for (std::size_t j = 0; j < shared.size(); j += step) {
          const Observation& a_j = observations[by_frame[a][shared[j]]];
          const Observation& b_j = observations[by_frame[b][shared[j]]];
          errors.push_back(
              MeanViewError(intrinsics[b], candidate * a_j.cam_from_board, *b_j.view, board));
        }
        const double score = internal::Percentile(errors, 0.5);
        if (score < best) {
          best = score;
          edges[a][b].b_from_a = candidate;
        }
      }
    }
  }
  // The maximum spanning tree (Prim) from the camera with the most views.
  int reference = 0;
  for (int c = 1; c < n; ++c) {
    if (by_frame[c].size() > by_frame[reference].size()) reference = c;
  }
  std::vector<std::optional<Pose>> ref_from_cam(n);
  ref_from_cam[reference] = Pose::Identity();
  for (int added = 1; added < n; ++added) {
    int best_a = -1, best_b = -1, best_shared = 0;
    for (int a = 0; a < n; ++a) {
      if (!ref_from_cam[a]) continue;
      for (int b = 0; b < n; ++b) {
        if (ref_from_cam[b] || edges[a][b].shared < options.min_shared_views) continue;
        if (edges[a][b].shared > best_shared) {
          best_shared = edges[a][b].shared;
          best_a = a;
          best_b = b;
        }
      }
    }
    if (best_b < 0) {
      std::string lost;
      for (int c = 0; c < n; ++c) {
        if (!ref_from_cam[c]) lost += (lost.empty() ? "'" : ", '") + names[c] + "'";
      }
      throw InputError("camera " + lost +
                       " never sees the board together with the rest of the rig (at least " +
                       std::to_string(options.min_shared_views) +
                       " frames in common with a placed camera are needed): it cannot be placed");
    }
    ref_from_cam[best_b] = *ref_from_cam[best_a] * edges[best_a][best_b].b_from_a.inverse();
  }
  // Parameters: cameras' cam_from_ref, intrinsics, boards' ref_from_board.
  std::vector<std::array<double, 6>> camera_parameters(n);
  std::vector<std::array<double, 9>> intrinsic_parameters(n);
  for (int c = 0; c < n; ++c) {
    camera_parameters[c] = ToParameters(ref_from_cam[c]->inverse());
    intrinsic_parameters[c] = ToParameters(intrinsics[c]);
  }
  std::map<std::int64_t, std::array<double, 6>> board_parameters;
  {
    std::map<std::int64_t, std::size_t> best_view;
    for (std::size_t i = 0; i < observations.size(); ++i) {
      const auto it = best_view.find(observations[i].frame);
      if (it == best_view.end() || observations[i].view->detection.ids.size() >
                                       observations[it->second].view->detection.ids.size()) {
        best_view[observations[i].frame] = i;
      }
    }
    for (const auto& [frame, i] : best_view) {
      const Observation& o = observations[i];
      board_parameters[frame] = ToParameters(*ref_from_cam[o.camera] * o.cam_from_board);
    }
  }
  auto residuals = [&](const Observation& o) {
    std::vector<double> errors;
    for (std::size_t k = 0; k < o.view->detection.ids.size(); ++k) {
      const ReprojectionCost cost(board.corners[static_cast<std::size_t>(o.view->detection.ids[k])],
                                  o.view->detection.pixels[k]);
      double r[2];
      cost(camera_parameters[o.camera].data(), intrinsic_parameters[o.camera].data(),
           board_parameters.at(o.frame).data(), r);
      errors.push_back(std::hypot(r[0], r[1]));
    }
    return errors;
  };
  RigResult result;
  {
    std::vector<double> all;
    for (const Observation& o : observations) {
      const std::vector<double> e = residuals(o);
      all.insert(all.end(), e.begin(), e.end());
    }
    result.initial_mean_px = internal::Mean(all);
  }
  ceres::Problem problem;
  for (const Observation& o : observations) {
    for (std::size_t k = 0; k < o.view->detection.ids.size(); ++k) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 9, 6>(
          new ReprojectionCost(board.corners[static_cast<std::size_t>(o.view->detection.ids[k])],
                               o.view->detection.pixels[k]));
      problem.AddResidualBlock(
          cost, new ceres::HuberLoss(options.huber_px), camera_parameters[o.camera].data(),
          intrinsic_parameters[o.camera].data(), board_parameters.at(o.frame).data());
    }
  }
  problem.SetParameterBlockConstant(camera_parameters[reference].data());
  for (int c = 0; c < n; ++c) {
    if (!options.refine_intrinsics)
      problem.SetParameterBlockConstant(intrinsic_parameters[c].data());
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = 1;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.solver = summary.BriefReport();
  if (summary.termination_type == ceres::FAILURE) {
    throw InputError("bundle adjustment failed: " + summary.message);
  }

  // The world: the floor, y up, metres.
  std::vector<Pose> cam_from_ref(n);
  for (int c = 0; c < n; ++c) cam_from_ref[c] = FromParameters(camera_parameters[c]);
  Pose ref_from_world = Pose::Identity();
  if (options.floor_frame) {
    const auto it = board_parameters.find(*options.floor_frame);
    if (it == board_parameters.end()) {
      throw InputError("--floor " + std::to_string(*options.floor_frame) +
                       ": no camera saw the board in that frame");
    }
    Pose board_from_world = Pose::Identity();
    board_from_world.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // face up: y_world = -z_board
    ref_from_world = FromParameters(it->second) * board_from_world;
    result.floor = "the board lies on the floor in frame " + std::to_string(*options.floor_frame);
  } else {
    // Up: the cameras' mean up (they stand upright); the floor through the
    // lowest board corner seen; z towards the first camera.
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    for (int c = 0; c < n; ++c) up -= cam_from_ref[c].linear().row(1).transpose();
    up.normalize();
    double lowest = 1e300;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& [frame, p] : board_parameters) {
      const Pose ref_from_board = FromParameters(p);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& corner : board.corners) {
        const Eigen::Vector3d x = ref_from_board * corner;
        lowest = std::min(lowest, up.dot(x));
        mean += x;
      }
      centroid += mean / static_cast<double>(board.corners.size());
    }
    centroid /= static_cast<double>(board_parameters.size());
    const Eigen::Vector3d origin = centroid - (up.dot(centroid) - lowest) * up;
    Eigen::Vector3d towards = cam_from_ref[0].inverse().translation() - origin;
    towards -= up.dot(towards) * up;
    if (towards.norm() < 1e-9) towards = Eigen::Vector3d::UnitX() - up.x() * up;
    const Eigen::Vector3d z = towards.normalized();
    const Eigen::Vector3d x = up.cross(z);
    ref_from_world.linear().col(0) = x;
    ref_from_world.linear().col(1) = up;
    ref_from_world.linear().col(2) = z;
    ref_from_world.translation() = origin;
    result.floor = "fitted: up from the cameras, the floor through the lowest board corner seen";
  }
  for (int c = 0; c < n; ++c) {
    CameraIntrinsics in = intrinsics[c];
    const std::array<double, 9>& p = intrinsic_parameters[c];
    in.fx = p[0];
    in.fy = p[1];
    in.cx = p[2];
    in.cy = p[3];
    for (int k = 0; k < 5; ++k) in.distortion[k] = p[4 + k];
    Camera camera = MakeCamera(in, cam_from_ref[c] * ref_from_world);
    camera.name = names[c];
    result.calibration.cameras.push_back(std::move(camera));
  }
  for (const auto& [frame, p] : board_parameters) {
    result.world_from_board[frame] = ref_from_world.inverse() * FromParameters(p);
  }

  // The report's figures.
  std::vector<std::vector<double>> per_camera(n);
  std::vector<std::vector<double>> view_means(n);
  std::vector<double> all;
  for (const Observation& o : observations) {
    const std::vector<double> e = residuals(o);
    ViewReprojection view;
    view.camera = names[o.camera];
    view.frame_index = o.frame;
    view.corners = static_cast<int>(e.size());
    view.mean_px = internal::Mean(e);
    view.p95_px = internal::Percentile(e, 0.95);
    result.views.push_back(view);
    view_means[o.camera].push_back(view.mean_px);
    per_camera[o.camera].insert(per_camera[o.camera].end(), e.begin(), e.end());
    all.insert(all.end(), e.begin(), e.end());
  }
  result.mean_px = internal::Mean(all);
  result.p95_px = internal::Percentile(all, 0.95);
  std::vector<int> outliers(n, 0);
  for (ViewReprojection& view : result.views) {
    const int c =
        static_cast<int>(std::find(names.begin(), names.end(), view.camera) - names.begin());
    const double median = internal::Percentile(view_means[c], 0.5);
    view.outlier = view.mean_px > options.outlier_view_px && view.mean_px > 3 * median;
    outliers[c] += view.outlier ? 1 : 0;
  }
  for (int c = 0; c < n; ++c) {
    CameraError error;
    error.camera = names[c];
    error.views = static_cast<int>(view_means[c].size());
    error.corners = static_cast<int>(per_camera[c].size());
    error.mean_px = internal::Mean(per_camera[c]);
    error.p95_px = internal::Percentile(per_camera[c], 0.95);
    std::string what;
    if (error.views < 5) {
      what = "poor: only " + std::to_string(error.views) + " views; ";
    } else if (error.mean_px > 1.0 || error.p95_px > 3.0) {
      what = "poor: ";
    } else if (error.mean_px > 0.5 || outliers[c] > 0) {
      what = "check: ";
    } else {
      what = "good: ";
    }
    error.verdict =
        names[c] + ": " + what +
        Format("%.2f px mean, %.2f px p95, %d views", error.mean_px, error.p95_px, error.views) +
        (outliers[c] > 0 ? ", " + std::to_string(outliers[c]) + " outlier views" : "");
    result.cameras.push_back(error);
  }
  return result;
}

}  // namespace scanimate::calibration
