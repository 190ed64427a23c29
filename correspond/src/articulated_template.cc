#include "scanimate/correspond/articulated_template.h"

#include <algorithm>
#include <limits>

#include "scanimate/core/error.h"

namespace scanimate::correspond {

namespace {

// Indices of the `count` points of `from` nearest to any point of `to`
// (both subsampled to keep a large template quick).
std::vector<int> NearestTo(const Vertices& V, const std::vector<int>& from,
                           const std::vector<int>& to, std::size_t count) {
  constexpr std::size_t kSamples = 2000;
  const std::size_t stride = std::max<std::size_t>(1, to.size() / kSamples);
  std::vector<std::pair<double, int>> distance;
  distance.reserve(from.size());
  for (int v : from) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < to.size(); k += stride)
      best = std::min(best, (V.row(v) - V.row(to[k])).squaredNorm());
    distance.emplace_back(best, v);
  }
  count = std::min(count, distance.size());
  std::partial_sort(distance.begin(), distance.begin() + static_cast<std::ptrdiff_t>(count),
                    distance.end());
  std::vector<int> nearest;
  for (std::size_t k = 0; k < count; ++k) nearest.push_back(distance[k].second);
  return nearest;
}

}  // namespace

ArticulatedTemplate::ArticulatedTemplate(const Mesh& reference, const std::vector<int>& labels,
                                         const std::string& source)
    : reference_(reference), triangle_bone_(labels) {
  if (labels.size() != static_cast<std::size_t>(reference.F.rows())) {
    throw InputError(source + ": " + std::to_string(labels.size()) + " labels for the " +
                     std::to_string(reference.F.rows()) + " triangles of the template");
  }
  vertex_bone_.assign(reference.V.rows(), -1);
  std::array<std::vector<int>, kNumBones> vertices;
  for (int t = 0; t < reference.F.rows(); ++t) {
    const int bone = labels[t];
    if (bone < 0 || bone >= kNumBones) {
      throw InputError(source + ": triangle " + std::to_string(t) + " has label " +
                       std::to_string(bone) + ", not a bone");
    }
    for (int k = 0; k < 3; ++k) vertex_bone_[reference.F(t, k)] = bone;
  }
  for (int v = 0; v < reference.V.rows(); ++v)
    if (vertex_bone_[v] >= 0) vertices[vertex_bone_[v]].push_back(v);
  for (int b = 0; b < kNumBones; ++b) {
    if (vertices[b].empty()) {
      throw InputError(source + ": no triangle is labelled " + std::string(tracking::BoneName(b)) +
                       ": not the template's labels?");
    }
  }
  // A joint: where a segment and its parent overlap (the template's child
  // segment reaches into its parent), the mean of the child's vertices
  // nearest the parent and the parent's nearest the child, about one ring
  // of each.
  for (int b = 0; b < kNumBones; ++b) {
    const int parent = kBoneParent[b];
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    if (parent < 0) {
      for (int v : vertices[b]) sum += reference.V.row(v);
      joints_[b] = (sum / static_cast<double>(vertices[b].size())).transpose();
      continue;
    }
    const std::size_t ring = std::max<std::size_t>(3, vertices[b].size() / 20);
    std::vector<int> near = NearestTo(reference.V, vertices[b], vertices[parent], ring);
    const std::vector<int> parent_near =
        NearestTo(reference.V, vertices[parent], vertices[b], ring);
    near.insert(near.end(), parent_near.begin(), parent_near.end());
    for (int v : near) sum += reference.V.row(v);
    joints_[b] = (sum / static_cast<double>(near.size())).transpose();
  }
}

ArticulatedPose ArticulatedTemplate::ReferencePose() const {
  ArticulatedPose pose = ArticulatedPose::Zero();
  pose.head<3>() = joints_[0];
  return pose;
}

Vertices ArticulatedTemplate::Pose(const ArticulatedPose& pose) const {
  const auto transforms = Transforms(pose.data());
  Vertices out(reference_.V.rows(), 3);
  for (int v = 0; v < reference_.V.rows(); ++v) {
    const int bone = std::max(0, vertex_bone_[v]);  // an unused vertex goes with the pelvis
    out.row(v) = PosePoint(transforms[bone], bone, reference_.V.row(v).transpose()).transpose();
  }
  return out;
}

}  // namespace scanimate::correspond
