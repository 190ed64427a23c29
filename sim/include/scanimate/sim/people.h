#pragma once
// Generated people: the project's own scans and performers, built on the
// template skeleton (tracking/skeleton.h). A Person is one closed, manifold,
// smooth body surface in a rest pose with skinning weights on the template's
// 16 bones, so it can be posed by any PoseVector (linear blend skinning).
//
// Two sources:
//  - GeneratePerson: an implicit body (smooth union of ellipsoids and
//    tapered capsules attached to the bones, with muscle bulges, face relief
//    and fabric-like wrinkles) polygonised by marching tetrahedra, so the
//    surface is closed and manifold by construction; needs no data.
//  - BakeMakeHumanPerson: the MakeHuman hm08 base mesh with weighted targets
//    baked in (../shared/data/makehuman, CC0), its skeleton fitted from
//    default.mhskel and its weights from default_weights.mhw.
//
// Frames are the skeleton's: metres, y up, floor y = 0, the body faces +z,
// its left is +x.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::sim {

enum class PersonPreset {
  kAverage,     // adult, 1.75 m, average girths
  kTallSlim,    // adult, 1.90 m, slim
  kShortHeavy,  // adult, 1.62 m, heavy (wide waist, belly)
  kChild,       // about 8 years, 1.20 m, larger head, shorter legs
};
// "average", "tall_slim", "short_heavy", "child".
std::string_view PersonPresetName(PersonPreset preset);
// Inverse of PersonPresetName; throws InputError listing the names otherwise.
PersonPreset ParsePersonPreset(std::string_view name);
// All presets, in enum order.
std::vector<PersonPreset> AllPersonPresets();
// Standing height of a preset with seed 0 (metres).
double PersonPresetHeight(PersonPreset preset);

enum class RestPose {
  kAPose,  // arms 45 degrees down from horizontal (APose(45))
  kTPose,  // arms horizontal (the skeleton's zero pose)
};

struct PersonOptions {
  PersonPreset preset = PersonPreset::kAverage;
  // 0: the preset exactly. Otherwise a deterministic random variation of
  // height (about +-4 %), bone proportions (+-4 %), girths (+-8 %) and of the
  // surface detail.
  std::uint32_t seed = 0;
  // Triangle count of the surface; the result is within +-15 % of it.
  // Range 20,000 to 500,000.
  int target_triangles = 50000;
  RestPose rest_pose = RestPose::kAPose;

  bool IsValid(std::string* why) const;
};

// Linear blend skinning weights on the template's bones.
struct SkinWeights {
  static constexpr int kMaxInfluences = 4;
  // #V by kMaxInfluences: bone index (0..kNumBones-1) of each influence;
  // unused slots have bone 0 and weight 0.
  Eigen::Matrix<int, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> bones;
  // #V by kMaxInfluences: the influences' weights, each >= 0, summing to 1 per
  // vertex, sorted in decreasing order.
  Eigen::Matrix<double, Eigen::Dynamic, kMaxInfluences, Eigen::RowMajor> weights;

  int NumVertices() const { return static_cast<int>(bones.rows()); }
  // Weight of `bone` at vertex v (0 when it is not among its influences).
  double WeightOf(int v, int bone) const;
};

struct Person {
  // The scan in its rest pose: metres, y up, feet on the floor (min y = 0).
  Mesh rest_mesh;
  tracking::BodyShape shape;       // the template skeleton's bone lengths for this body
  tracking::PoseVector rest_pose;  // the pose of that skeleton the rest mesh stands in
  SkinWeights weights;             // one row per rest_mesh vertex
  std::string name;                // preset or recipe name
};

// Builds one body. Deterministic for given options. Throws
// std::invalid_argument when the options are invalid (IsValid's reason).
Person GeneratePerson(const PersonOptions& options);

// A body from a file (a scan): a closed mesh standing upright (y up, metres),
// facing +z, in `rest_pose` (A- or T-pose). It is moved onto the floor and
// centred on the y axis; the skeleton is the default proportions scaled to
// its height; the weights fall off with the distance to each bone. Throws
// InputError naming `name` when the mesh is empty, not upright or of an
// implausible height (0.5 to 2.5 m).
Person SkinScannedBody(Mesh mesh, RestPose rest_pose, const std::string& name);

// Skinning matrices world_from_bone(pose) * world_from_bone(rest_pose)^-1 of
// the person's skeleton, one per bone.
std::array<tracking::RigidTransform<double>, tracking::kNumBones> SkinningTransforms(
    const Person& person, const tracking::PoseVector& pose);

// Linear blend skinning of the rest mesh to `pose` (#V by 3, same vertex
// order as person.rest_mesh.V). With pose == person.rest_pose the result
// equals the rest mesh to rounding.
Vertices PosePerson(const Person& person, const tracking::PoseVector& pose);

// The bone each rest-mesh triangle follows most (the largest skin weight
// summed over its three vertices): #F labels in the template's numbering,
// for matching against the template's segment labels.
std::vector<int> TriangleBones(const Person& person);

// ---------------------------------------------------------------------------
// MakeHuman (../shared/data/makehuman, CC0 assets).

// One MakeHuman target (sparse `index dx dy dz` vertex offsets in
// decimetres) and the weight it is added with.
struct MakeHumanTarget {
  std::string file;  // relative to <makehuman_dir>/targets, e.g.
                     // "macrodetails/universal-male-young-averagemuscle-maxweight.target"
  double weight = 1.0;
};

struct MakeHumanRecipe {
  std::string name;
  std::vector<MakeHumanTarget> targets;
};

// The named recipes: "heavy_male", "slim_female", "tall_muscular_male"
// (clearly different heights, volumes and shapes).
std::vector<MakeHumanRecipe> MakeHumanRecipes();
// The recipe of that name; throws InputError listing the names otherwise.
MakeHumanRecipe MakeHumanRecipeByName(std::string_view name);

// Bakes the recipe's targets into the hm08 base mesh (3dobjs/base.obj, group
// `body` only), converts to metres with the feet on the floor, fits the
// template skeleton's BodyShape and rest pose (an A-pose with the arms about
// 50 degrees down and the legs slightly apart) to the joints of
// rigs/default.mhskel, maps rigs/default_weights.mhw onto the 16 bones, and
// Loop-subdivides `subdivision_levels` times (new vertices get the average
// of their edge's weights). Throws InputError naming the file (and line or
// key) when a file is missing or malformed.
Person BakeMakeHumanPerson(const std::filesystem::path& makehuman_dir,
                           const MakeHumanRecipe& recipe, int subdivision_levels);

}  // namespace scanimate::sim
