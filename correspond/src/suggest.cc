#include "scanimate/correspond/suggest.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include <ceres/ceres.h>
#include <Eigen/Geometry>

#include "mesh_geometry.h"
#include "point_index.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::correspond {

namespace {

using retarget::Correspondences;

// A posed point of one bone pulled onto a target: point-to-plane along the
// target's normal, plus a little point-to-point so that sliding along a flat
// patch stays bounded.
struct PointPull {
  Eigen::Vector3d reference;  // the template point, reference coordinates
  Eigen::Vector3d target;
  Eigen::Vector3d normal;  // unit; zero for a pure point-to-point pull
  double weight = 1;
};
constexpr double kPointToPoint = 0.3;

// All pulls on one bone: the chain to the bone is posed once per evaluation.
struct BonePullCost {
  const ArticulatedTemplate* body;
  int bone;
  std::vector<PointPull> pulls;

  template <typename T>
  bool operator()(const T* pose, T* residuals) const {
    const auto transform = body->TransformOf(pose, bone);
    for (std::size_t k = 0; k < pulls.size(); ++k) {
      const PointPull& p = pulls[k];
      const Eigen::Matrix<T, 3, 1> d =
          body->PosePoint(transform, bone, p.reference) - p.target.cast<T>();
      residuals[4 * k] = T(p.weight) * d.dot(p.normal.cast<T>());
      for (int i = 0; i < 3; ++i) residuals[4 * k + 1 + i] = T(p.weight * kPointToPoint) * d[i];
    }
    return true;
  }
};

// Rotations and bone scales kept near where the fit started.
struct PriorCost {
  ArticulatedPose start;
  double rotation_weight;
  double scale_weight;
  static constexpr int kResiduals = 3 * (kNumBones - 1) + kNumBones;

  template <typename T>
  bool operator()(const T* pose, T* residuals) const {
    int r = 0;
    for (int i = kRotationParam + 3; i < kBoneScaleParam; ++i)
      residuals[r++] = T(rotation_weight) * (pose[i] - T(start[i]));
    for (int b = 0; b < kNumBones; ++b) {
      const int i = kBoneScaleParam + b;
      residuals[r++] = T(scale_weight) * (pose[i] - T(start[i]));
    }
    return true;
  }
};

void Solve(const ArticulatedTemplate& body, std::vector<std::vector<PointPull>> pulls_per_bone,
           const ArticulatedPose& start, double rotation_weight, double scale_weight,
           ArticulatedPose* pose) {
  ceres::Problem problem;
  for (int b = 0; b < kNumBones; ++b) {
    auto& pulls = pulls_per_bone[b];
    if (pulls.empty()) continue;
    const int residuals = static_cast<int>(4 * pulls.size());
    auto* cost = new ceres::AutoDiffCostFunction<BonePullCost, ceres::DYNAMIC, kPoseParams>(
        new BonePullCost{&body, b, std::move(pulls)}, residuals);
    problem.AddResidualBlock(cost, nullptr, pose->data());
  }
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<PriorCost, PriorCost::kResiduals, kPoseParams>(
          new PriorCost{start, rotation_weight, scale_weight}),
      nullptr, pose->data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 25;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
}

// Every `stride`-th element of `rows`, at most `count` of them.
std::vector<int> Sample(const std::vector<int>& rows, int count) {
  const std::size_t stride =
      std::max<std::size_t>(1, rows.size() / static_cast<std::size_t>(std::max(1, count)));
  std::vector<int> out;
  for (std::size_t k = 0; k < rows.size(); k += stride) out.push_back(rows[k]);
  return out;
}

struct Match {
  int bone;
  Eigen::Vector3d reference, target, normal;
  double distance;
};

// Trims the worst matches (beyond kTrim times the median distance, but never
// those within `floor`), then weighs the rest so that each direction counts
// as a mean.
void AddMatches(const std::vector<Match>& matches, double floor, double direction_weight,
                std::vector<std::vector<PointPull>>* pulls, std::vector<double>* kept_distances) {
  constexpr double kTrim = 2.5;
  if (matches.empty()) return;
  std::vector<double> distances;
  distances.reserve(matches.size());
  for (const auto& m : matches) distances.push_back(m.distance);
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  const double limit = std::max(floor, kTrim * distances[distances.size() / 2]);
  std::size_t kept = 0;
  for (const auto& m : matches) kept += m.distance <= limit;
  const double weight =
      direction_weight / std::sqrt(static_cast<double>(std::max<std::size_t>(1, kept)));
  for (const auto& m : matches) {
    if (m.distance > limit) continue;
    (*pulls)[m.bone].push_back({m.reference, m.target, m.normal, weight});
    if (kept_distances) kept_distances->push_back(m.distance);
  }
}

std::string Percent(double fraction) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f %%", 100 * fraction);
  return text;
}

}  // namespace

bool SuggestOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (markers_per_segment < 1 || markers_per_segment > 1000)
    return fail("markers_per_segment must be in 1..1000");
  if (rounds < 0 || rounds > 100) return fail("rounds must be in 0..100");
  if (samples < 10 || samples > 1000000) return fail("samples must be in 10..1000000");
  if (!(unsure_distance > 0 && unsure_distance < 1))
    return fail("unsure_distance must be in (0, 1)");
  return true;
}

Suggestion SuggestCorrespondences(const ArticulatedTemplate& body, const Mesh& scan,
                                  const Correspondences& anchors, const SuggestOptions& options,
                                  const std::string& output) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("suggest: " + why);
  const Mesh& reference = body.reference();
  const std::string anchor_source = anchors.source.empty() ? "anchors" : anchors.source;
  for (std::size_t k = 0; k < anchors.pairs.size(); ++k) {
    const auto& a = anchors.pairs[k];
    if (a.template_triangle < 0 || a.template_triangle >= reference.F.rows() ||
        a.target_triangle < 0 || a.target_triangle >= scan.F.rows()) {
      throw InputError(anchor_source + ": pairs[" + std::to_string(k) + "]" +
                       (a.name.empty() ? "" : " (" + a.name + ")") +
                       ": a triangle index out of range (the template has " +
                       std::to_string(reference.F.rows()) + " triangles, the scan " +
                       std::to_string(scan.F.rows()) + ")");
    }
  }
  if (!anchors.pairs.empty() && anchors.pairs.size() < 3) {
    throw InputError(anchor_source + ": " + std::to_string(anchors.pairs.size()) +
                     " anchor pair(s): at least 3 (better about six: head, hands, feet, pelvis) "
                     "are needed to place the template");
  }
  if (scan.F.rows() == 0) throw InputError(output + ": the scan has no triangles");

  // The body: the scan's components that are not a pedestal or a fragment.
  const MeshReport report = CheckMesh(scan);
  const std::vector<retarget::ScanComponent> parts = retarget::ClassifyScanComponents(scan);
  std::vector<char> body_component(report.num_components, 0);
  for (const auto& part : parts) body_component[part.component] = part.body;
  std::vector<int> body_vertices;
  for (int v = 0; v < scan.V.rows(); ++v) {
    const int c = report.vertex_component[v];
    if (c >= 0 && body_component[c]) body_vertices.push_back(v);
  }
  std::vector<char> used_vertex(scan.V.rows(), 0);
  for (int t = 0; t < scan.F.rows(); ++t)
    for (int k = 0; k < 3; ++k) used_vertex[scan.F(t, k)] = 1;
  std::erase_if(body_vertices, [&](int v) { return !used_vertex[v]; });
  Eigen::RowVector3d body_min = scan.V.row(body_vertices.front()), body_max = body_min;
  for (int v : body_vertices) {
    body_min = body_min.cwiseMin(scan.V.row(v));
    body_max = body_max.cwiseMax(scan.V.row(v));
  }
  Suggestion result;
  result.body_height = body_max.y() - body_min.y();
  const double height = std::max(result.body_height, 1e-9);

  // The start: a similarity from the anchors, or the boxes' alignment.
  const Eigen::MatrixX3d template_centroids = TriangleCentroids(reference);
  const Eigen::MatrixX3d scan_centroids = TriangleCentroids(scan);
  ArticulatedPose pose = body.ReferencePose();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  if (!anchors.pairs.empty()) {
    const int n = static_cast<int>(anchors.pairs.size());
    Eigen::Matrix3Xd from(3, n), to(3, n);
    for (int k = 0; k < n; ++k) {
      from.col(k) = template_centroids.row(anchors.pairs[k].template_triangle).transpose();
      to.col(k) = scan_centroids.row(anchors.pairs[k].target_triangle).transpose();
    }
    const Eigen::Matrix3Xd centred = from.colwise() - from.rowwise().mean();
    const Eigen::Vector3d spread = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
    if (spread[1] < 1e-3 * std::max(spread[0], 1e-12)) {
      throw InputError(anchor_source +
                       ": the anchors' template triangles lie in a line: "
                       "they cannot place the template (give anchors on the head, hands, feet "
                       "and pelvis)");
    }
    const Eigen::Matrix4d similarity = Eigen::umeyama(from, to, true);
    scale = similarity.block<3, 1>(0, 0).norm();
    rotation = similarity.block<3, 3>(0, 0) / scale;
    shift = similarity.block<3, 1>(0, 3);
  } else {
    const Eigen::RowVector3d template_min = reference.V.colwise().minCoeff();
    const Eigen::RowVector3d template_max = reference.V.colwise().maxCoeff();
    scale = height / std::max(template_max.y() - template_min.y(), 1e-9);
    // Bottom centres meet.
    Eigen::Vector3d template_base = 0.5 * (template_min + template_max).transpose();
    Eigen::Vector3d scan_base = 0.5 * (body_min + body_max).transpose();
    template_base.y() = template_min.y();
    scan_base.y() = body_min.y();
    shift = scan_base - scale * template_base;
  }
  pose.head<3>() = scale * rotation * body.joints()[0] + shift;
  pose[3] = std::log(scale);
  const Eigen::AngleAxisd global(rotation);
  pose.segment<3>(kRotationParam) = global.angle() * global.axis();
  // Weights in scan units, so that the fit reads the same at any scale.
  const double rotation_weight = (anchors.pairs.empty() ? 0.03 : 0.01) * height;
  const double scale_weight = 0.05 * height;
  std::vector<std::vector<PointPull>> anchor_pulls(kNumBones);
  for (const auto& a : anchors.pairs) {
    const int bone = body.triangle_bone()[a.template_triangle];
    anchor_pulls[bone].push_back({template_centroids.row(a.template_triangle).transpose(),
                                  scan_centroids.row(a.target_triangle).transpose(),
                                  Eigen::Vector3d::Zero(),
                                  3.0 / std::sqrt(static_cast<double>(anchors.pairs.size()))});
  }
  const Vertices scan_normals = VertexNormals(scan);
  const PointIndex scan_index(scan.V, body_vertices);
  const std::vector<int> scan_samples = Sample(body_vertices, options.samples);
  std::vector<int> template_vertices;
  for (int v = 0; v < reference.V.rows(); ++v)
    if (body.vertex_bone()[v] >= 0) template_vertices.push_back(v);
  const std::vector<int> template_samples = Sample(template_vertices, options.samples);
  constexpr double kFacing = 0.3;  // normals closer than ~73 degrees may match

  // One fit from `start`: the anchors first, then articulated ICP. Returns
  // the kept template-to-scan distances of the last round, and in *gap the
  // mean distance of all matches both ways (comparable between starts).
  auto fit = [&](const ArticulatedPose& start, ArticulatedPose* pose, double* gap) {
    *pose = start;
    if (!anchors.pairs.empty())
      Solve(body, anchor_pulls, start, rotation_weight, scale_weight, pose);
    std::vector<double> last_distances;
    for (int round = 0; round <= options.rounds; ++round) {
      const Vertices posed = body.Pose(*pose);
      const Mesh posed_mesh{posed, reference.F};
      const Vertices posed_normals = VertexNormals(posed_mesh);
      std::vector<std::vector<PointPull>> pulls = anchor_pulls;
      std::vector<double> distances;
      double gap_sum = 0;
      std::size_t gap_count = 0;
      // Template to scan.
      Vertices queries(template_samples.size(), 3);
      for (std::size_t k = 0; k < template_samples.size(); ++k)
        queries.row(k) = posed.row(template_samples[k]);
      std::vector<Match> matches;
      const auto to_scan = scan_index.Nearest(queries);
      for (std::size_t k = 0; k < to_scan.size(); ++k) {
        const int v = template_samples[k];
        const int s = to_scan[k].first;
        gap_sum += std::sqrt(to_scan[k].second), ++gap_count;
        if (posed_normals.row(v).dot(scan_normals.row(s)) < kFacing) continue;
        matches.push_back({body.vertex_bone()[v], reference.V.row(v).transpose(),
                           scan.V.row(s).transpose(), scan_normals.row(s).transpose(),
                           std::sqrt(to_scan[k].second)});
      }
      AddMatches(matches, 0.01 * height, 1.0, &pulls, &distances);
      // Scan to template.
      const PointIndex template_index(posed, template_vertices);
      Vertices scan_queries(scan_samples.size(), 3);
      for (std::size_t k = 0; k < scan_samples.size(); ++k)
        scan_queries.row(k) = scan.V.row(scan_samples[k]);
      const auto to_template = template_index.Nearest(scan_queries);
      std::vector<Match> back;
      for (std::size_t k = 0; k < to_template.size(); ++k) {
        const int s = scan_samples[k];
        const int v = to_template[k].first;
        gap_sum += std::sqrt(to_template[k].second), ++gap_count;
        if (posed_normals.row(v).dot(scan_normals.row(s)) < kFacing) continue;
        back.push_back({body.vertex_bone()[v], reference.V.row(v).transpose(),
                        scan.V.row(s).transpose(), scan_normals.row(s).transpose(),
                        std::sqrt(to_template[k].second)});
      }
      AddMatches(back, 0.01 * height, 1.0, &pulls, nullptr);
      last_distances = distances;
      *gap = gap_count ? gap_sum / static_cast<double>(gap_count) : 0;
      if (round == options.rounds) break;
      Solve(body, std::move(pulls), start, rotation_weight, scale_weight, pose);
    }
    return last_distances;
  };

  // Without anchors the arms may hang lower or higher than the template's
  // (an A-pose template, a T-pose scan, a statue's arms at its sides): the
  // fit starts from the template's arms as they are and 45 degrees up and
  // down, and the closest fit is kept.
  std::vector<ArticulatedPose> starts{pose};
  if (anchors.pairs.empty()) {
    for (const double degrees : {45.0, -45.0}) {
      ArticulatedPose arms = pose;
      const double radians = degrees * M_PI / 180;
      arms.segment<3>(kRotationParam + 3 * static_cast<int>(tracking::Bone::kLeftUpperArm)) =
          Eigen::Vector3d(0, 0, radians);
      arms.segment<3>(kRotationParam + 3 * static_cast<int>(tracking::Bone::kRightUpperArm)) =
          Eigen::Vector3d(0, 0, -radians);
      starts.push_back(arms);
    }
  }
  double best_gap = std::numeric_limits<double>::infinity();
  std::vector<double> last_distances;
  for (const ArticulatedPose& start : starts) {
    ArticulatedPose fitted;
    double gap = 0;
    std::vector<double> distances = fit(start, &fitted, &gap);
    if (gap < best_gap) best_gap = gap, pose = fitted, last_distances = std::move(distances);
  }
  result.pose = pose;
  result.posed_template = body.Pose(pose);
  double sum = 0;
  for (double d : last_distances) sum += d * d;
  result.fit_rms = last_distances.empty() ? 0 : std::sqrt(sum / last_distances.size());
  if (!anchors.pairs.empty()) {
    const auto transforms = body.Transforms(pose.data());
    double anchor_sum = 0;
    for (const auto& a : anchors.pairs) {
      const int bone = body.triangle_bone()[a.template_triangle];
      anchor_sum += (body.PosePoint(transforms[bone], bone,
                                    template_centroids.row(a.template_triangle).transpose()) -
                     scan_centroids.row(a.target_triangle).transpose())
                        .squaredNorm();
    }
    result.anchor_rms = std::sqrt(anchor_sum / anchors.pairs.size());
  }

  // Each body triangle of the scan takes the bone of the nearest posed
  // template point.
  const Mesh posed_mesh{result.posed_template, reference.F};
  const PointIndex posed_index(result.posed_template, template_vertices);
  std::vector<int> body_triangles;
  for (int t = 0; t < scan.F.rows(); ++t)
    if (body_component[report.vertex_component[scan.F(t, 0)]]) body_triangles.push_back(t);
  Vertices body_centroids(body_triangles.size(), 3);
  for (std::size_t k = 0; k < body_triangles.size(); ++k)
    body_centroids.row(k) = scan_centroids.row(body_triangles[k]);
  const auto nearest_template = posed_index.Nearest(body_centroids);
  std::array<std::vector<int>, kNumBones> scan_triangles_of;
  for (std::size_t k = 0; k < body_triangles.size(); ++k)
    scan_triangles_of[body.vertex_bone()[nearest_template[k].first]].push_back(body_triangles[k]);

  // Each marker candidate: the nearest scan triangle of its bone, preferring
  // one that faces the same way.
  const Eigen::MatrixX3d posed_centroids = TriangleCentroids(posed_mesh);
  const Eigen::MatrixX3d posed_triangle_normals = TriangleNormals(posed_mesh);
  const Eigen::MatrixX3d scan_triangle_normals = TriangleNormals(scan);
  const std::vector<int> candidates =
      tracking::TemplateMarkerTriangles(body.triangle_bone(), options.markers_per_segment);
  std::vector<char> taken(scan.F.rows(), 0);
  // A scan much wider than the template (a belly, a dress) lies far from it
  // everywhere: a marker is unsure when it lies well beyond the fit's own
  // spread, not merely beyond a fixed distance.
  const double unsure_distance = std::max(options.unsure_distance * height, 3 * result.fit_rms);
  std::array<int, kNumBones> per_bone{}, unsure_per_bone{};
  constexpr double kSameWay = 0.5;  // cos 60 degrees
  for (int t : candidates) {
    const int bone = body.triangle_bone()[t];
    int best = -1;
    double best_score = std::numeric_limits<double>::infinity();
    for (int s : scan_triangles_of[bone]) {
      if (taken[s]) continue;
      const double distance = (scan_centroids.row(s) - posed_centroids.row(t)).norm();
      const bool same_way =
          scan_triangle_normals.row(s).dot(posed_triangle_normals.row(t)) >= kSameWay;
      const double score = same_way ? distance : 3 * distance + 0.05 * height;
      if (score < best_score) best_score = score, best = s;
    }
    if (best < 0) continue;
    taken[best] = 1;
    const std::string name =
        std::string(tracking::BoneName(bone)) + " " + std::to_string(++per_bone[bone]);
    const double distance = (scan_centroids.row(best) - posed_centroids.row(t)).norm();
    const bool same_way =
        scan_triangle_normals.row(best).dot(posed_triangle_normals.row(t)) >= kSameWay;
    if (distance > unsure_distance || !same_way) {
      result.unsure.push_back(static_cast<int>(result.correspondences.pairs.size()));
      ++unsure_per_bone[bone];
    }
    result.correspondences.pairs.push_back({t, best, name});
  }
  result.notes.push_back(
      std::string("template posed onto the scan ") +
      (anchors.pairs.empty() ? "from its rest pose (no anchors)"
                             : "from " + std::to_string(anchors.pairs.size()) + " anchors (" +
                                   Percent(result.anchor_rms / height) + " of the height off)") +
      ": surface fit within " + Percent(result.fit_rms / height) + " of the body's height, " +
      std::to_string(result.correspondences.pairs.size()) + " markers, " +
      std::to_string(result.unsure.size()) + " unsure");
  for (int b = 0; b < kNumBones; ++b) {
    if (per_bone[b] == 0) {
      result.notes.push_back(std::string(tracking::BoneName(b)) +
                             ": no scan triangle found for it: mark it by hand");
    } else if (unsure_per_bone[b] > 0) {
      result.notes.push_back(std::string(tracking::BoneName(b)) + ": " +
                             std::to_string(unsure_per_bone[b]) + " of " +
                             std::to_string(per_bone[b]) +
                             " markers unsure (far from the posed template, or facing away): "
                             "check them");
    }
  }
  retarget::FixUnmarkedComponents(scan, &result.correspondences, &result.notes);
  result.correspondences.source = output;
  retarget::ValidateCorrespondences(result.correspondences, reference, scan, output);
  return result;
}

}  // namespace scanimate::correspond
