#include "scanimate/sim/people.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "body_field.h"
#include "implicit_mesher.h"
#include "people_internal.h"
#include "scanimate/core/error.h"

namespace scanimate::sim {
using tracking::APose;
using tracking::BodyShape;
using tracking::kBoneParent;
using tracking::kNumBones;
using tracking::PoseVector;
using tracking::RigidTransform;
using tracking::Skeleton;
using tracking::TPose;

namespace {

using internal::Girths;

struct PresetSpec {
  PersonPreset preset;
  std::string_view name;
  double height;
  BodyShape base;  // proportions before scaling to the height
  Girths girths;
};

PresetSpec MakeSpec(PersonPreset preset) {
  PresetSpec spec;
  spec.preset = preset;
  BodyShape& b = spec.base;
  Girths& g = spec.girths;
  switch (preset) {
    case PersonPreset::kAverage:
      spec.name = "average";
      spec.height = 1.75;
      break;
    case PersonPreset::kTallSlim:
      spec.name = "tall_slim";
      spec.height = 1.90;
      b.thigh_length *= 1.04;
      b.shank_length *= 1.04;
      b.shoulder_half_width *= 0.97;
      b.hip_half_width *= 0.95;
      g = {.head = 0.97,
           .neck = 0.9,
           .shoulders = 0.9,
           .chest_width = 0.92,
           .chest_depth = 0.85,
           .waist_width = 0.85,
           .waist_depth = 0.82,
           .belly = 0.7,
           .hip_width = 0.9,
           .hip_depth = 0.88,
           .buttocks = 0.88,
           .upper_arm = 0.85,
           .forearm = 0.88,
           .hand = 0.95,
           .thigh = 0.85,
           .calf = 0.88,
           .foot = 0.95,
           .muscle = 0.9};
      break;
    case PersonPreset::kShortHeavy:
      spec.name = "short_heavy";
      spec.height = 1.62;
      b.thigh_length *= 0.97;
      b.shank_length *= 0.97;
      b.shoulder_half_width *= 1.06;
      b.hip_half_width *= 1.12;
      g = {.head = 1.04,
           .neck = 1.25,
           .shoulders = 1.15,
           .chest_width = 1.12,
           .chest_depth = 1.3,
           .waist_width = 1.35,
           .waist_depth = 1.45,
           .belly = 1.8,
           .hip_width = 1.22,
           .hip_depth = 1.25,
           .buttocks = 1.25,
           .upper_arm = 1.3,
           .forearm = 1.2,
           .hand = 1.08,
           .thigh = 1.28,
           .calf = 1.2,
           .foot = 1.08,
           .muscle = 1.0};
      break;
    case PersonPreset::kChild:
      spec.name = "child";
      spec.height = 1.20;
      b.head_length *= 1.32;
      b.thigh_length *= 0.9;
      b.shank_length *= 0.9;
      b.upper_arm_length *= 0.93;
      b.forearm_length *= 0.93;
      b.hand_length *= 0.9;
      b.foot_length *= 0.95;
      b.shoulder_half_width *= 0.92;
      b.hip_half_width *= 0.95;
      g = {.head = 1.0,
           .neck = 0.95,
           .shoulders = 0.95,
           .chest_width = 1.0,
           .chest_depth = 1.05,
           .waist_width = 1.05,
           .waist_depth = 1.1,
           .belly = 1.1,
           .hip_width = 0.95,
           .hip_depth = 1.0,
           .buttocks = 0.95,
           .upper_arm = 0.95,
           .forearm = 0.95,
           .hand = 1.05,
           .thigh = 0.95,
           .calf = 0.95,
           .foot = 1.05,
           .muscle = 0.75};
      break;
  }
  return spec;
}

double UniformSigned(std::mt19937& rng) { return 2.0 * (rng() / 4294967296.0) - 1.0; }

// The preset varied by the seed (seed 0: unchanged).
void VaryBySeed(std::uint32_t seed, PresetSpec* spec) {
  if (seed == 0) return;
  std::mt19937 rng(seed);
  spec->height *= 1.0 + 0.04 * UniformSigned(rng);
  BodyShape& b = spec->base;
  for (double* length :
       {&b.hip_half_width, &b.hip_drop, &b.pelvis_length, &b.abdomen_length, &b.chest_length,
        &b.head_length, &b.shoulder_half_width, &b.shoulder_height, &b.upper_arm_length,
        &b.forearm_length, &b.hand_length, &b.thigh_length, &b.shank_length, &b.ankle_height,
        &b.foot_length, &b.heel_length}) {
    *length *= 1.0 + 0.04 * UniformSigned(rng);
  }
  Girths& g = spec->girths;
  for (double* girth :
       {&g.head, &g.neck, &g.shoulders, &g.chest_width, &g.chest_depth, &g.waist_width,
        &g.waist_depth, &g.belly, &g.hip_width, &g.hip_depth, &g.buttocks, &g.upper_arm, &g.forearm,
        &g.hand, &g.thigh, &g.calf, &g.foot, &g.muscle}) {
    *girth *= 1.0 + 0.08 * UniformSigned(rng);
  }
}

// Spacing of the polygonisation grid for about `target` triangles: start
// from a guess, count the triangles on a coarse grid, extrapolate (the count
// goes as 1 / spacing^2), build, and correct when off by over 8 %. When the
// grid is coarse next to a thin part (the thumb at 20 K triangles) the
// sampling can add a tiny handle: then the grid is shifted by a fraction of
// a cell and the surface rebuilt, keeping it genus 0.
template <typename MakeField>
Mesh PolygoniseToTarget(const MakeField& make_field, int target, double girth_scale,
                        double* final_spacing) {
  constexpr double kTrianglesPerArea = 2.2;  // marching tetrahedra, about
  const double area_guess = 1.9 * girth_scale * girth_scale;
  const double coarse = std::sqrt(kTrianglesPerArea * area_guess / std::min(target, 20000));
  auto options_for = [](const internal::BodyField& field, double spacing, int shift) {
    internal::MesherOptions options;
    options.box_min =
        field.Bounds().min() - spacing * (shift % 4) * Eigen::Vector3d(0.31, 0.17, 0.23);
    options.box_max = field.Bounds().max();
    options.spacing = spacing;
    return options;
  };
  const internal::BodyField coarse_field = make_field(coarse);
  const long coarse_count =
      internal::CountImplicitTriangles(coarse_field, options_for(coarse_field, coarse, 0));
  double spacing = coarse * std::sqrt(static_cast<double>(coarse_count) / target);
  Mesh best;
  int shift = 0;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const internal::BodyField field = make_field(spacing);
    Mesh mesh = internal::PolygoniseImplicit(field, options_for(field, spacing, shift));
    const double ratio = static_cast<double>(mesh.F.rows()) / target;
    if (std::abs(ratio - 1.0) > 0.08) {
      spacing *= std::sqrt(ratio);
      continue;
    }
    const long euler = mesh.V.rows() - mesh.F.rows() / 2;  // V - E + F, E = 3F / 2
    best = std::move(mesh);
    *final_spacing = spacing;
    if (euler == 2) break;
    ++shift;
  }
  if (best.F.rows() == 0) throw std::logic_error("GeneratePerson: triangle count not reached");
  return best;
}

}  // namespace

std::string_view PersonPresetName(PersonPreset preset) { return MakeSpec(preset).name; }

std::vector<PersonPreset> AllPersonPresets() {
  return {PersonPreset::kAverage, PersonPreset::kTallSlim, PersonPreset::kShortHeavy,
          PersonPreset::kChild};
}

PersonPreset ParsePersonPreset(std::string_view name) {
  std::string names;
  for (PersonPreset preset : AllPersonPresets()) {
    if (PersonPresetName(preset) == name) return preset;
    names += (names.empty() ? "" : ", ") + std::string(PersonPresetName(preset));
  }
  throw InputError("person preset '" + std::string(name) + "' is not one of: " + names);
}

double PersonPresetHeight(PersonPreset preset) { return MakeSpec(preset).height; }

bool PersonOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why) *why = "person options: " + message;
    return false;
  };
  bool known = false;
  for (PersonPreset p : AllPersonPresets()) known = known || p == preset;
  if (!known) return fail("unknown preset");
  if (target_triangles < 20000 || target_triangles > 500000) {
    return fail("target_triangles must be in [20000, 500000], got " +
                std::to_string(target_triangles));
  }
  if (rest_pose != RestPose::kAPose && rest_pose != RestPose::kTPose) {
    return fail("unknown rest pose");
  }
  return true;
}

double SkinWeights::WeightOf(int v, int bone) const {
  double w = 0;
  for (int k = 0; k < kMaxInfluences; ++k) {
    if (bones(v, k) == bone) w += weights(v, k);
  }
  return w;
}

namespace internal {

SkinWeights CompactWeights(const std::vector<std::array<double, kNumBones>>& dense) {
  SkinWeights out;
  const int n = static_cast<int>(dense.size());
  out.bones.setZero(n, SkinWeights::kMaxInfluences);
  out.weights.setZero(n, SkinWeights::kMaxInfluences);
  std::array<int, kNumBones> order;
  for (int v = 0; v < n; ++v) {
    for (int b = 0; b < kNumBones; ++b) order[b] = b;
    std::partial_sort(order.begin(), order.begin() + SkinWeights::kMaxInfluences, order.end(),
                      [&](int a, int b) {
                        return dense[v][a] > dense[v][b] || (dense[v][a] == dense[v][b] && a < b);
                      });
    double total = 0;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k)
      total += std::max(dense[v][order[k]], 0.0);
    if (!(total > 0)) throw std::logic_error("skin weights: vertex without influence");
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      const double w = std::max(dense[v][order[k]], 0.0) / total;
      out.bones(v, k) = w > 0 ? order[k] : 0;
      out.weights(v, k) = w;
    }
  }
  return out;
}

void SmoothDenseWeights(const Triangles& F, int iterations,
                        std::vector<std::array<double, kNumBones>>* dense) {
  const int n = static_cast<int>(dense->size());
  const VertexAdjacency adjacency = BuildVertexAdjacency(n, F);
  std::vector<std::array<double, kNumBones>> next(n);
  for (int iteration = 0; iteration < iterations; ++iteration) {
    for (int v = 0; v < n; ++v) {
      const int begin = adjacency.offsets[v], end = adjacency.offsets[v + 1];
      std::array<double, kNumBones> mean{};
      for (int e = begin; e < end; ++e) {
        const auto& w = (*dense)[adjacency.adjacency[e]];
        for (int b = 0; b < kNumBones; ++b) mean[b] += w[b];
      }
      const double inv = end > begin ? 1.0 / (end - begin) : 0.0;
      for (int b = 0; b < kNumBones; ++b) {
        next[v][b] = end > begin ? 0.5 * (*dense)[v][b] + 0.5 * inv * mean[b] : (*dense)[v][b];
      }
    }
    dense->swap(next);
  }
}

}  // namespace internal

Person GeneratePerson(const PersonOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  PresetSpec spec = MakeSpec(options.preset);
  VaryBySeed(options.seed, &spec);

  Person person;
  person.name = std::string(spec.name);
  if (options.seed != 0) person.name += "_seed" + std::to_string(options.seed);
  person.shape = spec.base.ScaledToHeight(spec.height);
  person.rest_pose = options.rest_pose == RestPose::kAPose ? APose(45.0) : TPose();
  const double girth_scale = spec.height / 1.75;

  auto make_field = [&](double spacing) {
    return internal::BodyField(person.shape, person.rest_pose, spec.girths, girth_scale,
                               0.8 * spacing, options.seed);
  };
  double spacing = 0;
  person.rest_mesh =
      PolygoniseToTarget(make_field, options.target_triangles, girth_scale, &spacing);

  // Feet on the floor: move the mesh down onto y = 0 and the skeleton with it.
  const double min_y = person.rest_mesh.V.col(1).minCoeff();
  person.rest_mesh.V.col(1).array() -= min_y;
  person.rest_pose[1] -= min_y;  // root_ty

  // Skinning weights: per vertex, the bones whose primitives are nearest
  // (the nearest bone, its parent and its children only, so nothing leaks
  // between neighbouring limbs), falling off with the distance beyond the
  // nearest; then diffused over the surface and cut to four bones.
  const internal::BodyField field = make_field(spacing);
  const int num_vertices = static_cast<int>(person.rest_mesh.V.rows());
  std::vector<std::array<double, kNumBones>> dense(num_vertices);
  const double falloff = 0.012 * girth_scale;
  for (int v = 0; v < num_vertices; ++v) {
    Eigen::Vector3d p = person.rest_mesh.V.row(v).transpose();
    p.y() += min_y;
    const auto distance = field.BoneDistances(p);
    const int nearest =
        static_cast<int>(std::min_element(distance.begin(), distance.end()) - distance.begin());
    auto& w = dense[v];
    w.fill(0.0);
    for (int b = 0; b < kNumBones; ++b) {
      const bool related = b == nearest || kBoneParent[nearest] == b || kBoneParent[b] == nearest;
      if (related) w[b] = std::exp(-(distance[b] - distance[nearest]) / falloff);
    }
  }
  // About 2 cm of diffusion whatever the resolution.
  const double edge = std::sqrt(2.0 * 1.9 * girth_scale * girth_scale /
                                std::max<Eigen::Index>(person.rest_mesh.F.rows(), 1));
  const int iterations =
      std::clamp(static_cast<int>(std::lround(10.0 * std::pow(0.011 / edge, 2))), 4, 120);
  internal::SmoothDenseWeights(person.rest_mesh.F, iterations, &dense);
  person.weights = internal::CompactWeights(dense);
  return person;
}

std::array<RigidTransform<double>, kNumBones> SkinningTransforms(const Person& person,
                                                                 const PoseVector& pose) {
  const Skeleton skeleton(person.shape);
  const auto posed = skeleton.WorldFromBone(pose);
  const auto rest = skeleton.WorldFromBone(person.rest_pose);
  std::array<RigidTransform<double>, kNumBones> skinning;
  for (int b = 0; b < kNumBones; ++b) {
    skinning[b].rotation = posed[b].rotation * rest[b].rotation.transpose();
    skinning[b].translation = posed[b].translation - skinning[b].rotation * rest[b].translation;
  }
  return skinning;
}

Vertices PosePerson(const Person& person, const PoseVector& pose) {
  const auto skinning = SkinningTransforms(person, pose);
  const Vertices& V = person.rest_mesh.V;
  if (person.weights.NumVertices() != V.rows()) {
    throw std::invalid_argument("PosePerson: weights and rest mesh differ in vertex count");
  }
  Vertices out(V.rows(), 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d x = V.row(v).transpose();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      const double w = person.weights.weights(v, k);
      if (w == 0) continue;
      y += w * (skinning[person.weights.bones(v, k)] * x);
    }
    out.row(v) = y.transpose();
  }
  return out;
}

namespace {

double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

}  // namespace

Person SkinScannedBody(Mesh mesh, RestPose rest_pose, const std::string& name) {
  if (mesh.V.rows() < 4 || mesh.F.rows() < 4) throw InputError(name + ": the body mesh is empty");
  const Eigen::RowVector3d low = mesh.V.colwise().minCoeff(), high = mesh.V.colwise().maxCoeff();
  const double height = high.y() - low.y();
  if (!(height >= 0.5 && height <= 2.5)) {
    throw InputError(name + ": the body is " + std::to_string(height) +
                     " m tall (expected metres, y up, 0.5 to 2.5 m)");
  }
  if (std::max(high.x() - low.x(), high.z() - low.z()) > 1.2 * height) {
    throw InputError(name + ": the body is wider than it is tall: not standing upright with y up?");
  }
  // Feet on the floor, centred on the y axis.
  const Eigen::RowVector3d shift(-(low.x() + high.x()) / 2, -low.y(), -(low.z() + high.z()) / 2);
  mesh.V.rowwise() += shift;

  Person person;
  person.name = name;
  person.shape = BodyShape().ScaledToHeight(height);
  person.rest_pose = rest_pose == RestPose::kTPose ? TPose() : APose(45.0);
  person.rest_mesh = std::move(mesh);

  // Each bone as the segment from its joint to its first child's joint (the
  // spine continues the pelvis, the neck the chest), or to its end.
  const Skeleton skeleton(person.shape);
  const auto joints = skeleton.JointPositions(person.rest_pose);
  std::array<Eigen::Vector3d, kNumBones> far_end = skeleton.EndPositions(person.rest_pose);
  std::array<bool, kNumBones> has_child{};
  for (int bone = 1; bone < kNumBones; ++bone) {
    const int parent = kBoneParent[bone];
    if (!has_child[parent]) far_end[parent] = joints[bone];
    has_child[parent] = true;
  }
  const int num_vertices = static_cast<int>(person.rest_mesh.V.rows());
  std::vector<std::array<double, kNumBones>> dense(num_vertices);
  const double falloff = 0.012 * height / 1.75;
  for (int v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d p = person.rest_mesh.V.row(v).transpose();
    std::array<double, kNumBones> distance;
    for (int b = 0; b < kNumBones; ++b) distance[b] = DistanceToSegment(p, joints[b], far_end[b]);
    const int nearest =
        static_cast<int>(std::min_element(distance.begin(), distance.end()) - distance.begin());
    auto& w = dense[v];
    w.fill(0.0);
    for (int b = 0; b < kNumBones; ++b) {
      const bool related = b == nearest || kBoneParent[nearest] == b || kBoneParent[b] == nearest;
      if (related) w[b] = std::exp(-(distance[b] - distance[nearest]) / falloff);
    }
  }
  internal::SmoothDenseWeights(person.rest_mesh.F, 10, &dense);
  person.weights = internal::CompactWeights(dense);
  return person;
}

std::vector<int> TriangleBones(const Person& person) {
  const Triangles& F = person.rest_mesh.F;
  std::vector<int> bones(F.rows());
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    std::array<double, kNumBones> weight{};
    for (int corner = 0; corner < 3; ++corner) {
      for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
        weight[person.weights.bones(F(t, corner), k)] += person.weights.weights(F(t, corner), k);
      }
    }
    bones[t] = static_cast<int>(std::max_element(weight.begin(), weight.end()) - weight.begin());
  }
  return bones;
}

}  // namespace scanimate::sim
