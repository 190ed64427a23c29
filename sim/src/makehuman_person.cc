// BakeMakeHumanPerson: MakeHuman's hm08 base mesh with weighted targets,
// its default skeleton fitted onto the template skeleton and its default
// skinning weights mapped onto the template's 16 bones.
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "people_internal.h"
#include "scanimate/core/error.h"
#include "scanimate/sim/people.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::sim {
using tracking::BodyShape;
using tracking::Bone;
using tracking::FirstDof;
using tracking::kNumBones;
using tracking::NumDofs;
using tracking::PoseVector;
using tracking::Skeleton;
using tracking::TPose;

namespace {

constexpr double kDecimetresToMetres = 0.1;

std::ifstream OpenOrThrow(const std::filesystem::path& path, const std::string& what) {
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(path.string() + ": " + what + " not found");
  }
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open " + what);
  return in;
}

std::string LineError(const std::filesystem::path& path, int line, const std::string& message) {
  return path.string() + ":" + std::to_string(line) + ": " + message;
}

// base.obj: every vertex (the helper groups' too: targets and joints index
// them) and the `body` group's faces, fan-triangulated like ReadObjGroup.
struct BaseMesh {
  std::vector<Eigen::Vector3d> vertices;    // all, decimetres
  std::vector<Eigen::Vector3i> body_faces;  // indices into vertices
};

BaseMesh ReadBaseMesh(const std::filesystem::path& path) {
  std::ifstream in = OpenOrThrow(path, "MakeHuman base mesh");
  BaseMesh base;
  std::string line, group;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.size() < 2) continue;
    if (line[0] == 'v' && line[1] == ' ') {
      std::istringstream s(line.substr(2));
      Eigen::Vector3d v;
      if (!(s >> v.x() >> v.y() >> v.z())) throw InputError(LineError(path, number, "bad vertex"));
      base.vertices.push_back(v);
    } else if ((line[0] == 'g' || line[0] == 'o') && line[1] == ' ') {
      std::istringstream s(line.substr(2));
      s >> group;
    } else if (line[0] == 'f' && line[1] == ' ' && group == "body") {
      std::istringstream s(line.substr(2));
      std::vector<int> polygon;
      std::string token;
      while (s >> token) {
        int index = 0;
        try {
          index = std::stoi(token.substr(0, token.find('/')));
        } catch (const std::exception&) {
          throw InputError(LineError(path, number, "bad face index '" + token + "'"));
        }
        if (index < 0) index += static_cast<int>(base.vertices.size()) + 1;
        if (index < 1 || index > static_cast<int>(base.vertices.size())) {
          throw InputError(LineError(path, number, "face index out of range"));
        }
        polygon.push_back(index - 1);
      }
      if (polygon.size() < 3) throw InputError(LineError(path, number, "face with < 3 vertices"));
      for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
        base.body_faces.emplace_back(polygon[0], polygon[k], polygon[k + 1]);
      }
    }
  }
  if (base.body_faces.empty()) throw InputError(path.string() + ": no faces in group 'body'");
  return base;
}

// Adds weight * offsets of one target file to `vertices`.
void ApplyTarget(const std::filesystem::path& path, double weight,
                 std::vector<Eigen::Vector3d>* vertices) {
  std::ifstream in = OpenOrThrow(path, "MakeHuman target");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream s(line);
    long index = -1;
    Eigen::Vector3d d;
    std::string rest;
    if (!(s >> index >> d.x() >> d.y() >> d.z()) || (s >> rest)) {
      throw InputError(LineError(path, number, "expected 'index dx dy dz', got '" + line + "'"));
    }
    if (index < 0 || index >= static_cast<long>(vertices->size())) {
      throw InputError(LineError(path, number,
                                 "vertex index " + std::to_string(index) + " out of range (" +
                                     std::to_string(vertices->size()) + " vertices)"));
    }
    (*vertices)[index] += weight * d;
  }
}

nlohmann::json ReadJson(const std::filesystem::path& path, const std::string& what) {
  std::ifstream in = OpenOrThrow(path, what);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path.string() + ": not valid JSON: " + e.what());
  }
}

struct MhSkeleton {
  std::map<std::string, Eigen::Vector3d> joints;  // joint name -> position (dm)
  struct MhBone {
    std::string head, tail, parent;
  };
  std::map<std::string, MhBone> bones;
};

MhSkeleton ReadMhSkeleton(const std::filesystem::path& path,
                          const std::vector<Eigen::Vector3d>& vertices) {
  const nlohmann::json json = ReadJson(path, "MakeHuman skeleton");
  MhSkeleton skeleton;
  try {
    for (const auto& [name, indices] : json.at("joints").items()) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int count = 0;
      for (const auto& index : indices) {
        const int i = index.get<int>();
        if (i < 0 || i >= static_cast<int>(vertices.size())) {
          throw InputError(path.string() + ": joints." + name + ": vertex " + std::to_string(i) +
                           " out of range");
        }
        sum += vertices[i];
        ++count;
      }
      if (count == 0) throw InputError(path.string() + ": joints." + name + ": no vertices");
      skeleton.joints[name] = sum / count;
    }
    for (const auto& [name, bone] : json.at("bones").items()) {
      MhSkeleton::MhBone b;
      b.head = bone.at("head").get<std::string>();
      b.tail = bone.at("tail").get<std::string>();
      if (!bone.at("parent").is_null()) b.parent = bone.at("parent").get<std::string>();
      skeleton.bones[name] = b;
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path.string() + ": " + e.what());
  }
  return skeleton;
}

// The template bone a MakeHuman bone's skin follows: the named core bones
// here, any other (fingers, toes, face, eyes) through its parents.
int TemplateBoneOf(const std::string& mh_bone, const MhSkeleton& skeleton) {
  static const std::map<std::string, Bone> kCore = {
      {"root", Bone::kPelvis},
      {"spine05", Bone::kPelvis},
      {"spine04", Bone::kPelvis},
      {"pelvis.L", Bone::kPelvis},
      {"pelvis.R", Bone::kPelvis},
      {"spine03", Bone::kAbdomen},
      {"spine02", Bone::kAbdomen},
      {"spine01", Bone::kChest},
      {"clavicle.L", Bone::kChest},
      {"clavicle.R", Bone::kChest},
      {"breast.L", Bone::kChest},
      {"breast.R", Bone::kChest},
      {"shoulder01.L", Bone::kChest},
      {"shoulder01.R", Bone::kChest},
      {"neck01", Bone::kHead},
      {"neck02", Bone::kHead},
      {"neck03", Bone::kHead},
      {"head", Bone::kHead},
      {"upperarm01.L", Bone::kLeftUpperArm},
      {"upperarm02.L", Bone::kLeftUpperArm},
      {"lowerarm01.L", Bone::kLeftForearm},
      {"lowerarm02.L", Bone::kLeftForearm},
      {"wrist.L", Bone::kLeftHand},
      {"upperarm01.R", Bone::kRightUpperArm},
      {"upperarm02.R", Bone::kRightUpperArm},
      {"lowerarm01.R", Bone::kRightForearm},
      {"lowerarm02.R", Bone::kRightForearm},
      {"wrist.R", Bone::kRightHand},
      {"upperleg01.L", Bone::kLeftThigh},
      {"upperleg02.L", Bone::kLeftThigh},
      {"lowerleg01.L", Bone::kLeftShank},
      {"lowerleg02.L", Bone::kLeftShank},
      {"foot.L", Bone::kLeftFoot},
      {"upperleg01.R", Bone::kRightThigh},
      {"upperleg02.R", Bone::kRightThigh},
      {"lowerleg01.R", Bone::kRightShank},
      {"lowerleg02.R", Bone::kRightShank},
      {"foot.R", Bone::kRightFoot},
  };
  std::string name = mh_bone;
  for (int depth = 0; depth < 64 && !name.empty(); ++depth) {
    const auto core = kCore.find(name);
    if (core != kCore.end()) return static_cast<int>(core->second);
    const auto bone = skeleton.bones.find(name);
    if (bone == skeleton.bones.end()) return -1;
    name = bone->second.parent;
  }
  return -1;
}

// Points `end` (in the frame of `bone`) that should land on `target` (world).
struct AimTerm {
  Bone bone;
  Eigen::Vector3d end;
  Eigen::Vector3d target;
};

// The rotational degrees of freedom of `bones` chosen (Gauss-Newton,
// numerical Jacobian) so that the terms' points land on their targets, the
// rest of the pose held; a small Tikhonov term keeps the unobserved angles
// (the twist of a bone with one term) at zero.
void FitRotations(const Skeleton& skeleton, const std::vector<Bone>& bones,
                  const std::vector<AimTerm>& terms, PoseVector* pose) {
  std::vector<int> dofs;
  for (Bone bone : bones) {
    const int b = static_cast<int>(bone);
    for (int d = FirstDof(b); d < FirstDof(b) + NumDofs(b); ++d) dofs.push_back(d);
  }
  const int n = static_cast<int>(dofs.size()), m = 3 * static_cast<int>(terms.size());
  auto residual = [&](const PoseVector& p) {
    const auto frames = skeleton.WorldFromBone(p);
    Eigen::VectorXd r(m);
    for (std::size_t t = 0; t < terms.size(); ++t) {
      r.segment<3>(3 * t) =
          frames[static_cast<int>(terms[t].bone)] * terms[t].end - terms[t].target;
    }
    return r;
  };
  constexpr double kRegularisation = 1e-4;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::VectorXd r = residual(*pose);
    Eigen::MatrixXd J(m, n);
    Eigen::VectorXd angles(n);
    for (int d = 0; d < n; ++d) {
      PoseVector p = *pose;
      p[dofs[d]] += 1e-6;
      J.col(d) = (residual(p) - r) / 1e-6;
      angles[d] = (*pose)[dofs[d]];
    }
    const Eigen::MatrixXd A = J.transpose() * J + kRegularisation * Eigen::MatrixXd::Identity(n, n);
    const Eigen::VectorXd step = A.ldlt().solve(-(J.transpose() * r + kRegularisation * angles));
    for (int d = 0; d < n; ++d) (*pose)[dofs[d]] += step[d];
    if (step.norm() < 1e-10) break;
  }
}

struct FittedSkeleton {
  BodyShape shape;
  PoseVector rest_pose;
};

// `joint(name)`: MakeHuman joint positions in metres, floor at y = 0.
template <typename JointOf>
FittedSkeleton FitSkeleton(const JointOf& joint, const Mesh& body) {
  auto head_of = [&](const std::string& bone) { return joint(bone, true); };
  auto tail_of = [&](const std::string& bone) { return joint(bone, false); };
  const Eigen::Vector3d pelvis = head_of("spine05"), spine = head_of("spine03"),
                        chest = head_of("spine01"), neck = head_of("neck01");
  const double top_y = body.V.col(1).maxCoeff();
  Eigen::Vector3d head_top = tail_of("head");
  head_top.y() = top_y;

  struct Side {
    Eigen::Vector3d shoulder, elbow, wrist, tip, hip, knee, ankle, toe;
    double heel_z;
  };
  std::array<Side, 2> sides;  // left (.L, +x), right (.R)
  for (int i = 0; i < 2; ++i) {
    const std::string s = i == 0 ? ".L" : ".R";
    Side& side = sides[i];
    side.shoulder = head_of("upperarm01" + s);
    side.elbow = head_of("lowerarm01" + s);
    side.wrist = head_of("wrist" + s);
    side.tip = tail_of("finger3-3" + s);
    side.hip = head_of("upperleg01" + s);
    side.knee = head_of("lowerleg01" + s);
    side.ankle = head_of("foot" + s);
    // Toe tip and heel from the mesh: the foot's vertices below the ankle.
    double toe_z = -std::numeric_limits<double>::infinity();
    double heel_z = std::numeric_limits<double>::infinity();
    Eigen::Vector3d toe = side.ankle;
    for (Eigen::Index v = 0; v < body.V.rows(); ++v) {
      const Eigen::Vector3d p = body.V.row(v).transpose();
      if (p.y() > side.ankle.y() || (p.x() > 0) != (i == 0)) continue;
      if (p.z() > toe_z) {
        toe_z = p.z();
        toe = p;
      }
      heel_z = std::min(heel_z, p.z());
    }
    side.toe = Eigen::Vector3d(side.ankle.x(), 0.0, toe_z);  // straight ahead: no foot yaw
    side.heel_z = heel_z;
  }
  auto mean = [&](auto member) { return 0.5 * (member(sides[0]) + member(sides[1])); };

  FittedSkeleton fit;
  BodyShape& b = fit.shape;
  b.hip_half_width = mean([&](const Side& s) { return std::abs(s.hip.x() - pelvis.x()); });
  b.hip_drop = std::max(0.005, mean([&](const Side& s) { return pelvis.y() - s.hip.y(); }));
  b.pelvis_length = (spine - pelvis).norm();
  b.abdomen_length = (chest - spine).norm();
  b.chest_length = (neck - chest).norm();
  b.head_length = top_y - neck.y();
  b.shoulder_half_width = mean([&](const Side& s) { return std::abs(s.shoulder.x() - chest.x()); });
  b.shoulder_height =
      std::max(0.01, mean([&](const Side& s) { return s.shoulder.y() - chest.y(); }));
  b.upper_arm_length = mean([](const Side& s) { return (s.elbow - s.shoulder).norm(); });
  b.forearm_length = mean([](const Side& s) { return (s.wrist - s.elbow).norm(); });
  b.hand_length = mean([](const Side& s) { return (s.tip - s.wrist).norm(); });
  b.thigh_length = mean([](const Side& s) { return (s.knee - s.hip).norm(); });
  b.shank_length = mean([](const Side& s) { return (s.ankle - s.knee).norm(); });
  b.ankle_height = mean([](const Side& s) { return s.ankle.y(); });
  b.foot_length = mean([](const Side& s) { return s.toe.z() - s.ankle.z(); });
  b.heel_length = std::max(0.01, mean([](const Side& s) { return s.ankle.z() - s.heel_z; }));
  // Aim every bone at MakeHuman's next joint, then re-measure each length
  // from the template's own parent joint (the template's shoulders and hips
  // sit where its chest and pelvis put them), and aim again: a few rounds
  // put the template's joints on MakeHuman's.
  PoseVector& pose = fit.rest_pose;
  for (int round = 0; round < 4; ++round) {
    std::string why;
    if (!b.IsValid(&why)) throw InputError("MakeHuman skeleton fit: " + why);
    const Skeleton skeleton(b);
    pose = TPose();
    pose.head<3>() = pelvis - skeleton.offsets()[static_cast<int>(Bone::kPelvis)];
    const auto& offsets = skeleton.offsets();
    const auto& ends = skeleton.end_offsets();
    auto at = [](Bone bone) { return static_cast<int>(bone); };
    FitRotations(skeleton, {Bone::kAbdomen}, {{Bone::kAbdomen, offsets[at(Bone::kChest)], chest}},
                 &pose);
    FitRotations(skeleton, {Bone::kChest}, {{Bone::kChest, offsets[at(Bone::kHead)], neck}}, &pose);
    FitRotations(skeleton, {Bone::kHead}, {{Bone::kHead, ends[at(Bone::kHead)], head_top}}, &pose);
    for (int i = 0; i < 2; ++i) {
      const bool left = i == 0;
      const Side& s = sides[i];
      const Bone upper = left ? Bone::kLeftUpperArm : Bone::kRightUpperArm;
      const Bone fore = left ? Bone::kLeftForearm : Bone::kRightForearm;
      const Bone hand = left ? Bone::kLeftHand : Bone::kRightHand;
      const Bone thigh = left ? Bone::kLeftThigh : Bone::kRightThigh;
      const Bone shank = left ? Bone::kLeftShank : Bone::kRightShank;
      const Bone foot = left ? Bone::kLeftFoot : Bone::kRightFoot;
      // Elbows and knees are hinges: the twist above them sets the plane in
      // which they bend, so each limb is fitted as a whole.
      FitRotations(skeleton, {upper, fore},
                   {{upper, offsets[at(fore)], s.elbow}, {fore, offsets[at(hand)], s.wrist}},
                   &pose);
      FitRotations(skeleton, {hand}, {{hand, ends[at(hand)], s.tip}}, &pose);
      FitRotations(skeleton, {thigh, shank},
                   {{thigh, offsets[at(shank)], s.knee}, {shank, offsets[at(foot)], s.ankle}},
                   &pose);
      FitRotations(skeleton, {foot}, {{foot, ends[at(foot)], s.toe}}, &pose);
    }
    if (round == 3) break;
    const auto frames = skeleton.WorldFromBone(pose);
    auto joint_at = [&](Bone bone) { return frames[static_cast<int>(bone)].translation; };
    b.abdomen_length = (chest - joint_at(Bone::kAbdomen)).norm();
    b.chest_length = (neck - joint_at(Bone::kChest)).norm();
    double shw = 0, sh = 0, ua = 0, fa = 0, hand = 0, tl = 0, sl = 0;
    for (int i = 0; i < 2; ++i) {
      const bool left = i == 0;
      const Side& s = sides[i];
      const auto& chest_frame = frames[static_cast<int>(Bone::kChest)];
      const Eigen::Vector3d in_chest =
          chest_frame.rotation.transpose() * (s.shoulder - chest_frame.translation);
      shw += 0.5 * std::abs(in_chest.x());
      sh += 0.5 * in_chest.y();
      ua += 0.5 * (s.elbow - joint_at(left ? Bone::kLeftUpperArm : Bone::kRightUpperArm)).norm();
      fa += 0.5 * (s.wrist - joint_at(left ? Bone::kLeftForearm : Bone::kRightForearm)).norm();
      hand += 0.5 * (s.tip - joint_at(left ? Bone::kLeftHand : Bone::kRightHand)).norm();
      tl += 0.5 * (s.knee - joint_at(left ? Bone::kLeftThigh : Bone::kRightThigh)).norm();
      sl += 0.5 * (s.ankle - joint_at(left ? Bone::kLeftShank : Bone::kRightShank)).norm();
    }
    b.shoulder_half_width = shw;
    b.shoulder_height = std::max(0.01, sh);
    b.upper_arm_length = ua;
    b.forearm_length = fa;
    b.hand_length = hand;
    b.thigh_length = tl;
    b.shank_length = sl;
  }
  return fit;
}

}  // namespace

std::vector<MakeHumanRecipe> MakeHumanRecipes() {
  // The race/gender targets carry the male or female body; the universal
  // ones add weight or muscle on top (MakeHuman's macro modifiers).
  return {
      {"heavy_male",
       {{"macrodetails/caucasian-male-young.target", 1.0},
        {"macrodetails/universal-male-young-averagemuscle-maxweight.target", 1.0},
        {"bodyshapes/bodyshapes-elvs-man-apple.target", 1.0}}},
      {"slim_female",
       {{"macrodetails/caucasian-female-young.target", 1.0},
        {"macrodetails/universal-female-young-averagemuscle-minweight.target", 1.0},
        {"bodyshapes/bodyshapes-elvs-fem-neat-hourglass.target", 0.5}}},
      {"tall_muscular_male",
       {{"macrodetails/african-male-young.target", 1.0},
        {"macrodetails/universal-male-young-maxmuscle-averageweight.target", 1.0},
        {"macrodetails/height/male-young-averagemuscle-averageweight-maxheight.target", 0.2},
        {"bodyshapes/bodyshapes-elvs-man-invert-triangle.target", 0.5}}},
  };
}

MakeHumanRecipe MakeHumanRecipeByName(std::string_view name) {
  std::string names;
  for (const MakeHumanRecipe& recipe : MakeHumanRecipes()) {
    if (recipe.name == name) return recipe;
    names += (names.empty() ? "" : ", ") + recipe.name;
  }
  throw InputError("MakeHuman recipe '" + std::string(name) + "' is not one of: " + names);
}

Person BakeMakeHumanPerson(const std::filesystem::path& makehuman_dir,
                           const MakeHumanRecipe& recipe, int subdivision_levels) {
  if (subdivision_levels < 0 || subdivision_levels > 3) {
    throw InputError("BakeMakeHumanPerson: subdivision_levels must be in [0, 3], got " +
                     std::to_string(subdivision_levels));
  }
  BaseMesh base = ReadBaseMesh(makehuman_dir / "3dobjs" / "base.obj");
  for (const MakeHumanTarget& target : recipe.targets) {
    ApplyTarget(makehuman_dir / "targets" / target.file, target.weight, &base.vertices);
  }
  const std::filesystem::path skeleton_path = makehuman_dir / "rigs" / "default.mhskel";
  const MhSkeleton mh = ReadMhSkeleton(skeleton_path, base.vertices);

  // The body group alone, its vertices compacted in their original order,
  // in metres with the feet on the floor.
  const int num_all = static_cast<int>(base.vertices.size());
  std::vector<int> body_index(num_all, -1);
  for (const auto& f : base.body_faces)
    for (int k = 0; k < 3; ++k) body_index[f[k]] = 0;
  int num_body = 0;
  for (int v = 0; v < num_all; ++v)
    if (body_index[v] == 0) body_index[v] = num_body++;
  Mesh body;
  body.V.resize(num_body, 3);
  for (int v = 0; v < num_all; ++v) {
    if (body_index[v] >= 0) body.V.row(body_index[v]) = kDecimetresToMetres * base.vertices[v];
  }
  body.F.resize(static_cast<Eigen::Index>(base.body_faces.size()), 3);
  for (std::size_t f = 0; f < base.body_faces.size(); ++f)
    for (int k = 0; k < 3; ++k) body.F(f, k) = body_index[base.body_faces[f][k]];
  const double floor_y = body.V.col(1).minCoeff();
  body.V.col(1).array() -= floor_y;

  auto joint = [&](const std::string& bone, bool head) {
    const auto b = mh.bones.find(bone);
    if (b == mh.bones.end()) throw InputError(skeleton_path.string() + ": no bone '" + bone + "'");
    const std::string& name = head ? b->second.head : b->second.tail;
    const auto j = mh.joints.find(name);
    if (j == mh.joints.end()) {
      throw InputError(skeleton_path.string() + ": no joint '" + name + "' (bone " + bone + ")");
    }
    Eigen::Vector3d p = kDecimetresToMetres * j->second;
    p.y() -= floor_y;
    return p;
  };
  const FittedSkeleton fit = FitSkeleton(joint, body);

  // Weights: MakeHuman's per bone lists, summed per template bone.
  const std::filesystem::path weights_path = makehuman_dir / "rigs" / "default_weights.mhw";
  const nlohmann::json weights_json = ReadJson(weights_path, "MakeHuman weights");
  std::vector<std::array<double, kNumBones>> dense(num_body);
  for (auto& w : dense) w.fill(0.0);
  try {
    for (const auto& [mh_bone, list] : weights_json.at("weights").items()) {
      const int bone = TemplateBoneOf(mh_bone, mh);
      if (bone < 0) {
        throw InputError(weights_path.string() + ": weights." + mh_bone +
                         ": bone not in the skeleton");
      }
      for (const auto& pair : list) {
        const int v = pair.at(0).get<int>();
        const double w = pair.at(1).get<double>();
        if (v < 0 || v >= num_all || !(w >= 0)) {
          throw InputError(weights_path.string() + ": weights." + mh_bone + ": bad entry " +
                           pair.dump());
        }
        if (body_index[v] >= 0) dense[body_index[v]][bone] += w;
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(weights_path.string() + ": " + e.what());
  }
  // A vertex MakeHuman leaves unweighted takes its neighbours' weights.
  for (int pass = 0; pass < 8; ++pass) {
    bool missing = false;
    for (Eigen::Index f = 0; f < body.F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        auto& w = dense[body.F(f, k)];
        double total = 0;
        for (double x : w) total += x;
        if (total > 0) continue;
        missing = true;
        for (int j = 1; j < 3; ++j) {
          const auto& other = dense[body.F(f, (k + j) % 3)];
          for (int b = 0; b < kNumBones; ++b) w[b] += 0.5 * other[b];
        }
      }
    }
    if (!missing) break;
  }

  // Subdivide, each new (edge) vertex averaging its edge's weights.
  for (int level = 0; level < subdivision_levels; ++level) {
    const Mesh finer = LoopSubdivide(body, 1);
    std::vector<std::array<double, kNumBones>> finer_dense(finer.V.rows());
    for (Eigen::Index v = 0; v < body.V.rows(); ++v) finer_dense[v] = dense[v];
    for (Eigen::Index f = 0; f < body.F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        // Corner triangle 4f + k is (F(f, k), midpoint(k, k + 1), ...).
        const int midpoint = finer.F(4 * f + k, 1);
        const auto& a = dense[body.F(f, k)];
        const auto& b = dense[body.F(f, (k + 1) % 3)];
        for (int bone = 0; bone < kNumBones; ++bone)
          finer_dense[midpoint][bone] = 0.5 * (a[bone] + b[bone]);
      }
    }
    body = finer;
    dense.swap(finer_dense);
  }

  Person person;
  person.name = recipe.name;
  person.shape = fit.shape;
  person.rest_pose = fit.rest_pose;
  // Subdivision lifts the soles a little: back onto the floor, skeleton too.
  const double lift = body.V.col(1).minCoeff();
  body.V.col(1).array() -= lift;
  person.rest_pose[1] -= lift;
  person.rest_mesh = std::move(body);
  person.weights = internal::CompactWeights(dense);
  return person;
}

}  // namespace scanimate::sim
