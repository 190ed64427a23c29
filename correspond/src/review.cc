#include "scanimate/correspond/review.h"

#include <cmath>
#include <map>

#include <Eigen/Geometry>

#include "mesh_geometry.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::correspond {

using retarget::Correspondences;
using tracking::Bone;

const char* WarningKindName(WarningKind kind) {
  switch (kind) {
    case WarningKind::kComponentWithoutMarker:
      return "component_without_marker";
    case WarningKind::kDegenerateTriangle:
      return "degenerate_triangle";
    case WarningKind::kSideMismatch:
      return "side_mismatch";
    case WarningKind::kFewMarkers:
      return "few_markers";
    case WarningKind::kInvalid:
      return "invalid";
  }
  return "invalid";
}

namespace {

std::string PairLabel(const Correspondences& c, int k) {
  const auto& pair = c.pairs[k];
  return "marker " + std::to_string(k) + (pair.name.empty() ? "" : " (" + pair.name + ")");
}

// +1 for the template's left limbs, -1 for the right, 0 for the trunk.
int Side(int bone) {
  const std::string_view name = tracking::BoneName(bone);
  if (name.starts_with("left_")) return 1;
  if (name.starts_with("right_")) return -1;
  return 0;
}

}  // namespace

Review ReviewCorrespondences(const Correspondences& correspondences,
                             const ArticulatedTemplate& body, const Mesh& scan,
                             const std::string& source) {
  Review review;
  const Mesh& reference = body.reference();
  try {
    retarget::ValidateCorrespondences(correspondences, reference, scan, source);
  } catch (const InputError& e) {
    review.errors.push_back(e.what());
  }
  const int num_pairs = static_cast<int>(correspondences.pairs.size());
  std::vector<char> usable(num_pairs, 1);
  std::map<int, int> template_seen, scan_seen;
  for (int k = 0; k < num_pairs; ++k) {
    const auto& pair = correspondences.pairs[k];
    if (pair.template_triangle < 0 || pair.template_triangle >= reference.F.rows() ||
        pair.target_triangle < 0 || pair.target_triangle >= scan.F.rows()) {
      usable[k] = 0;
      review.warnings.push_back({WarningKind::kInvalid,
                                 PairLabel(correspondences, k) + ": a triangle index out of range",
                                 k, std::nullopt, std::nullopt});
      continue;
    }
    for (auto* seen : {&template_seen, &scan_seen}) {
      const int t = seen == &template_seen ? pair.template_triangle : pair.target_triangle;
      const auto [it, fresh] = seen->emplace(t, k);
      if (!fresh) {
        usable[k] = 0;
        review.warnings.push_back({WarningKind::kInvalid,
                                   PairLabel(correspondences, k) + ": its " +
                                       (seen == &template_seen ? "template" : "scan") +
                                       " triangle " + std::to_string(t) + " is also " +
                                       PairLabel(correspondences, it->second) + "'s",
                                   k, std::nullopt, std::nullopt});
      }
    }
  }

  // Degenerate marker triangles, on either side.
  const Eigen::VectorXd template_areas = DoubleAreas(reference);
  const Eigen::VectorXd scan_areas = DoubleAreas(scan);
  const double template_typical = template_areas.size() ? template_areas.mean() : 0;
  const double scan_typical = scan_areas.size() ? scan_areas.mean() : 0;
  constexpr double kDegenerate = 1e-6;  // of the mean triangle's area
  for (int k = 0; k < num_pairs; ++k) {
    if (!usable[k]) continue;
    const auto& pair = correspondences.pairs[k];
    const bool on_template =
        template_areas[pair.template_triangle] <= kDegenerate * template_typical;
    const bool on_scan = scan_areas[pair.target_triangle] <= kDegenerate * scan_typical;
    if (on_template || on_scan) {
      review.warnings.push_back(
          {WarningKind::kDegenerateTriangle,
           PairLabel(correspondences, k) + ": its " + (on_scan ? "scan" : "template") +
               " triangle " +
               std::to_string(on_scan ? pair.target_triangle : pair.template_triangle) +
               " has no area: pick a neighbour",
           k, body.triangle_bone()[pair.template_triangle], pair.target_triangle});
    }
  }

  // Scan components with neither a marker nor a fixed entry.
  if (scan.F.rows() > 0) {
    const MeshReport report = CheckMesh(scan);
    std::vector<char> covered(report.num_components, 0);
    for (int k = 0; k < num_pairs; ++k)
      if (usable[k])
        covered[report.vertex_component[scan.F(correspondences.pairs[k].target_triangle, 0)]] = 1;
    for (const auto& fixed : correspondences.fixed_components)
      if (fixed.target_triangle >= 0 && fixed.target_triangle < scan.F.rows())
        covered[report.vertex_component[scan.F(fixed.target_triangle, 0)]] = 1;
    std::vector<int> example(report.num_components, -1), size(report.num_components, 0);
    for (int t = 0; t < scan.F.rows(); ++t) {
      const int c = report.vertex_component[scan.F(t, 0)];
      if (example[c] < 0) example[c] = t;
      ++size[c];
    }
    int listed = 0, unlisted = 0;
    for (int c = 0; c < report.num_components; ++c) {
      if (covered[c] || example[c] < 0) continue;
      if (listed++ >= 10) {
        ++unlisted;
        continue;
      }
      review.warnings.push_back({WarningKind::kComponentWithoutMarker,
                                 "scan component " + std::to_string(c) + " (" +
                                     std::to_string(size[c]) + " triangles, containing triangle " +
                                     std::to_string(example[c]) +
                                     ") has no marker: mark it, or mark it fixed (kept at rest)",
                                 std::nullopt, std::nullopt, example[c]});
    }
    if (unlisted > 0) {
      review.warnings.push_back(
          {WarningKind::kComponentWithoutMarker,
           "and " + std::to_string(unlisted) + " more components without a marker", std::nullopt,
           std::nullopt, std::nullopt});
    }
  }

  // Left and right: the scan's markers mapped into the template's frame by
  // the similarity that best fits all of them; a left segment's marker that
  // lands clearly on the right (or the other way) is swapped or misplaced.
  std::vector<int> placed;
  for (int k = 0; k < num_pairs; ++k)
    if (usable[k]) placed.push_back(k);
  const Eigen::MatrixX3d template_centroids = TriangleCentroids(reference);
  const Eigen::MatrixX3d scan_centroids = TriangleCentroids(scan);
  constexpr int kMinForSides = 4;
  if (static_cast<int>(placed.size()) >= kMinForSides) {
    const int n = static_cast<int>(placed.size());
    Eigen::Matrix3Xd from(3, n), to(3, n);
    for (int i = 0; i < n; ++i) {
      const auto& pair = correspondences.pairs[placed[i]];
      from.col(i) = scan_centroids.row(pair.target_triangle).transpose();
      to.col(i) = template_centroids.row(pair.template_triangle).transpose();
    }
    const Eigen::Matrix3Xd centred = from.colwise() - from.rowwise().mean();
    const Eigen::Vector3d spread = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
    if (spread[1] > 1e-3 * spread[0]) {
      const Eigen::Matrix4d scan_to_template = Eigen::umeyama(from, to, true);
      // The template's midline and lateral axis (its left is +x).
      const double midline = body.joints()[0].x();
      const double margin = 0.5 * (body.joints()[static_cast<int>(Bone::kLeftThigh)].x() -
                                   body.joints()[static_cast<int>(Bone::kRightThigh)].x());
      for (int i = 0; i < n; ++i) {
        const auto& pair = correspondences.pairs[placed[i]];
        const int bone = body.triangle_bone()[pair.template_triangle];
        const int side = Side(bone);
        if (side == 0) continue;
        const Eigen::Vector3d mapped = (scan_to_template * from.col(i).homogeneous()).head<3>();
        if (side * (mapped.x() - midline) < -std::abs(margin)) {
          review.warnings.push_back(
              {WarningKind::kSideMismatch,
               PairLabel(correspondences, placed[i]) + ": on the template's " +
                   std::string(tracking::BoneName(bone)) + " but on the scan's " +
                   (side > 0 ? "right" : "left") + " side: left and right swapped?",
               placed[i], bone, pair.target_triangle});
        }
      }
    }
  }

  // Segments with too few markers to carry their rotation.
  std::array<int, kNumBones> per_bone{};
  for (int k : placed) ++per_bone[body.triangle_bone()[correspondences.pairs[k].template_triangle]];
  for (int b = 0; b < kNumBones; ++b) {
    if (per_bone[b] >= kFewMarkers) continue;
    review.warnings.push_back({WarningKind::kFewMarkers,
                               std::string(tracking::BoneName(b)) + ": " +
                                   std::to_string(per_bone[b]) +
                                   (per_bone[b] == 1 ? " marker" : " markers") + " (at least " +
                                   std::to_string(kFewMarkers) + " carry its rotation)",
                               std::nullopt, b, std::nullopt});
  }
  return review;
}

}  // namespace scanimate::correspond
