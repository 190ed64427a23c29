#include "scanimate/tracking/template_body.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <stdexcept>
#include <system_error>

#include <nlohmann/json.hpp>

#include "scanimate/core/error.h"

namespace scanimate::tracking {
namespace {

// One segment in its bone's frame: along `axis` from `start` to `end`
// (poles), with stations at start + near_cap and end - far_cap between
// which the cross-section goes linearly from the near to the far girth;
// beyond the stations, ellipsoidal caps of those depths.
struct SegmentLayout {
  Eigen::Vector3d axis;            // unit
  Eigen::Vector3d width_axis;      // unit; width_axis x thickness_axis = axis
  Eigen::Vector3d thickness_axis;  // unit
  double start = 0;
  double end = 0;
  double near_cap = 0;
  double far_cap = 0;
  SegmentGirth girth;
  // Cross-section centre offset along the thickness axis at the stations
  // (the feet: sole flat on the floor).
  double near_center = 0;
  double far_center = 0;
  // Superellipse exponent of the cross-sections: 2 = ellipse, larger = boxier.
  double exponent = 2;
};

double MeanRadius(double width, double thickness) { return 0.5 * (width + thickness); }

// Layout of every segment from the skeleton's shape and the girths. The
// cap depths are fractions of the local girth, so they scale with the body.
std::array<SegmentLayout, kNumBones> MakeLayouts(const BodyShape& s, const SegmentGirths& girths) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  std::array<SegmentLayout, kNumBones> layouts;
  auto set = [&](Bone bone, const Eigen::Vector3d& axis, const Eigen::Vector3d& width_axis,
                 const Eigen::Vector3d& thickness_axis, double start, double end, double near_cap,
                 double far_cap, double exponent) {
    SegmentLayout& l = layouts[static_cast<int>(bone)];
    l.axis = axis;
    l.width_axis = width_axis;
    l.thickness_axis = thickness_axis;
    l.start = start;
    l.end = end;
    l.near_cap = near_cap;
    l.far_cap = far_cap;
    l.girth = girths[bone];
    l.exponent = exponent;
  };
  const SegmentGirth& pelvis = girths[Bone::kPelvis];
  const SegmentGirth& abdomen = girths[Bone::kAbdomen];
  const SegmentGirth& chest = girths[Bone::kChest];
  // Torso: along +y; width x, thickness -z (x cross -z = +y).
  {
    // The pelvis reaches below the hip joints (the top of the thighs).
    const double near_cap = 0.55 * pelvis.near_thickness;
    const double station = -s.hip_drop - 0.2 * pelvis.near_thickness;
    const double far_cap = 0.2 * pelvis.far_thickness;
    set(Bone::kPelvis, y, x, -z, station - near_cap, s.pelvis_length + far_cap, near_cap, far_cap,
        2.5);
  }
  {
    const double near_cap = 0.2 * abdomen.near_thickness;
    const double far_cap = 0.2 * abdomen.far_thickness;
    set(Bone::kAbdomen, y, x, -z, -near_cap, s.abdomen_length + far_cap, near_cap, far_cap, 2.5);
  }
  {
    // The chest rounds off from the shoulders to a pole at the neck joint.
    const double near_cap = 0.2 * chest.near_thickness;
    const double far_cap = std::min(0.65 * chest.far_thickness, 0.5 * s.chest_length);
    set(Bone::kChest, y, x, -z, -near_cap, s.chest_length, near_cap, far_cap, 2.5);
  }
  {
    // Head: an ellipsoid from just below the neck joint to the crown, its
    // equator (near girth below, far girth above) a little above mid-height.
    const double start = -0.1 * s.head_length;
    const double near_station = 0.5 * s.head_length;
    const double far_station = 0.6 * s.head_length;
    set(Bone::kHead, y, x, -z, start, s.head_length, near_station - start,
        s.head_length - far_station, 2.0);
  }
  for (double side : {1.0, -1.0}) {
    const bool left = side > 0;
    const Eigen::Vector3d along = side * x;
    // Arms: width z, thickness y; z cross (-side y) = side x.
    const Eigen::Vector3d thickness_axis = -side * y;
    const Bone upper_arm = left ? Bone::kLeftUpperArm : Bone::kRightUpperArm;
    const Bone forearm = left ? Bone::kLeftForearm : Bone::kRightForearm;
    const Bone hand = left ? Bone::kLeftHand : Bone::kRightHand;
    {
      const SegmentGirth& g = girths[upper_arm];
      // Reaches into the chest by about its radius.
      const double near_cap = 1.0 * MeanRadius(g.near_width, g.near_thickness);
      const double far_cap = 0.7 * MeanRadius(g.far_width, g.far_thickness);
      set(upper_arm, along, z, thickness_axis, -near_cap, s.upper_arm_length + far_cap, near_cap,
          far_cap, 2.0);
    }
    {
      const SegmentGirth& g = girths[forearm];
      const double near_cap = 0.7 * MeanRadius(g.near_width, g.near_thickness);
      const double far_cap = 0.6 * MeanRadius(g.far_width, g.far_thickness);
      set(forearm, along, z, thickness_axis, -near_cap, s.forearm_length + far_cap, near_cap,
          far_cap, 2.0);
    }
    {
      // Hand: a flat box with rounded edges, ending at the hand tip.
      const SegmentGirth& g = girths[hand];
      const double near_cap = g.near_thickness;
      const double far_cap = std::min(0.6 * g.far_width, 0.4 * s.hand_length);
      set(hand, along, z, thickness_axis, -near_cap, s.hand_length, near_cap, far_cap, 4.0);
    }
    // Legs: along -y; width x, thickness z (x cross z = -y).
    const Bone thigh = left ? Bone::kLeftThigh : Bone::kRightThigh;
    const Bone shank = left ? Bone::kLeftShank : Bone::kRightShank;
    const Bone foot = left ? Bone::kLeftFoot : Bone::kRightFoot;
    {
      const SegmentGirth& g = girths[thigh];
      const double near_cap = 0.5 * MeanRadius(g.near_width, g.near_thickness);
      const double far_cap = 0.6 * MeanRadius(g.far_width, g.far_thickness);
      set(thigh, -y, x, z, -near_cap, s.thigh_length + far_cap, near_cap, far_cap, 2.0);
    }
    {
      const SegmentGirth& g = girths[shank];
      const double near_cap = 0.5 * MeanRadius(g.near_width, g.near_thickness);
      // Into the foot, never through the floor.
      const double far_cap =
          std::min(0.8 * MeanRadius(g.far_width, g.far_thickness), 0.6 * s.ankle_height);
      set(shank, -y, x, z, -near_cap, s.shank_length + far_cap, near_cap, far_cap, 2.0);
    }
    {
      // Foot: a rounded wedge from heel to toe tip along +z, width x,
      // thickness = half height along y (x cross y = z), sole on the floor.
      const SegmentGirth& g = girths[foot];
      const double near_cap = std::min(0.7 * g.near_width, 0.5 * s.heel_length);
      const double far_cap = std::min(0.8 * g.far_width, 0.3 * s.foot_length);
      set(foot, z, x, y, -s.heel_length, s.foot_length, near_cap, far_cap, 3.0);
      SegmentLayout& l = layouts[static_cast<int>(foot)];
      l.near_center = -s.ankle_height + g.near_thickness;
      l.far_center = -s.ankle_height + g.far_thickness;
    }
  }
  return layouts;
}

// Signed power of the superellipse: sign(c) |c|^(2 / exponent).
double SuperPower(double c, double exponent) {
  if (exponent == 2.0) return c;
  return std::copysign(std::pow(std::abs(c), 2.0 / exponent), c);
}

struct Ring {
  double axial;  // position along the axis
  double t;      // 0 at the near station, 1 at the far one (girth and centre)
  double scale;  // cap shrink factor cos(phi); 0 at a pole
};

// Rings from the near pole to the far pole: the two poles and `rings`
// between them, spread over the caps and the body by approximate arc length.
std::vector<Ring> MakeRings(const SegmentLayout& l, int rings) {
  const double a0 = l.start + l.near_cap;
  const double a1 = l.end - l.far_cap;
  const double r0 = MeanRadius(l.girth.near_width, l.girth.near_thickness);
  const double r1 = MeanRadius(l.girth.far_width, l.girth.far_thickness);
  const double half_pi = 0.5 * std::numbers::pi;
  const double arc0 = half_pi * std::sqrt(0.5 * (l.near_cap * l.near_cap + r0 * r0));
  const double arc1 = half_pi * std::sqrt(0.5 * (l.far_cap * l.far_cap + r1 * r1));
  const double arc_body = a1 - a0;
  const double total = arc0 + arc1 + arc_body;
  int n0 = std::max(2, static_cast<int>(std::lround(rings * arc0 / total)));
  int n1 = std::max(2, static_cast<int>(std::lround(rings * arc1 / total)));
  while (n0 + n1 > rings) (n0 > n1 ? n0 : n1) -= 1;  // rings >= 4 keeps both >= 2
  const int n_body = rings - n0 - n1;

  std::vector<Ring> out;
  out.reserve(rings + 2);
  out.push_back({l.start, 0.0, 0.0});
  for (int k = 1; k <= n0; ++k) {  // near cap; k = n0 is the near station
    const double phi = half_pi * (1.0 - static_cast<double>(k) / n0);
    out.push_back({a0 - l.near_cap * std::sin(phi), 0.0, std::cos(phi)});
  }
  for (int i = 1; i <= n_body; ++i) {  // strictly between the stations
    const double t = static_cast<double>(i) / (n_body + 1);
    out.push_back({a0 + (a1 - a0) * t, t, 1.0});
  }
  for (int k = 0; k < n1; ++k) {  // far cap; k = 0 is the far station
    const double phi = half_pi * static_cast<double>(k) / n1;
    out.push_back({a1 + l.far_cap * std::sin(phi), 1.0, std::cos(phi)});
  }
  out.push_back({l.end, 1.0, 0.0});
  return out;
}

// Appends one segment's bone-frame vertices and its triangles.
void AppendSegment(const SegmentLayout& l, const TemplateOptions& options,
                   std::vector<Eigen::Vector3d>* vertices,
                   std::vector<Eigen::Vector3i>* triangles) {
  const std::vector<Ring> rings = MakeRings(l, options.rings);
  const int around = options.around;
  const int first = static_cast<int>(vertices->size());
  auto point = [&](const Ring& ring, double cos_theta, double sin_theta) {
    const double width = (1 - ring.t) * l.girth.near_width + ring.t * l.girth.far_width;
    const double thickness = (1 - ring.t) * l.girth.near_thickness + ring.t * l.girth.far_thickness;
    const double center = (1 - ring.t) * l.near_center + ring.t * l.far_center;
    return Eigen::Vector3d(ring.axial * l.axis + center * l.thickness_axis +
                           ring.scale *
                               (width * SuperPower(cos_theta, l.exponent) * l.width_axis +
                                thickness * SuperPower(sin_theta, l.exponent) * l.thickness_axis));
  };
  // Near pole, rings, far pole.
  vertices->push_back(point(rings.front(), 0.0, 0.0));
  for (std::size_t r = 1; r + 1 < rings.size(); ++r) {
    for (int j = 0; j < around; ++j) {
      const double theta = 2.0 * std::numbers::pi * j / around;
      vertices->push_back(point(rings[r], std::cos(theta), std::sin(theta)));
    }
  }
  vertices->push_back(point(rings.back(), 0.0, 0.0));

  const int num_rings = static_cast<int>(rings.size()) - 2;
  const int near_pole = first;
  const int far_pole = first + 1 + num_rings * around;
  auto ring_vertex = [&](int r, int j) { return first + 1 + r * around + (j % around); };
  // theta increases counter-clockwise about the axis (width x thickness =
  // axis), the rings go from near to far: these windings face outward.
  for (int j = 0; j < around; ++j)
    triangles->emplace_back(near_pole, ring_vertex(0, j + 1), ring_vertex(0, j));
  for (int r = 0; r + 1 < num_rings; ++r) {
    for (int j = 0; j < around; ++j) {
      const int a = ring_vertex(r, j), b = ring_vertex(r, j + 1);
      const int c = ring_vertex(r + 1, j + 1), d = ring_vertex(r + 1, j);
      triangles->emplace_back(a, b, c);
      triangles->emplace_back(a, c, d);
    }
  }
  for (int j = 0; j < around; ++j)
    triangles->emplace_back(far_pole, ring_vertex(num_rings - 1, j),
                            ring_vertex(num_rings - 1, j + 1));
}

void SplitAlongAxis(const Eigen::Vector3d& p, const Eigen::Vector3d& axis, Eigen::Vector3d* axial,
                    Eigen::Vector3d* radial) {
  *axial = p.dot(axis) * axis;
  *radial = p - *axial;
}

[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& what) {
  throw InputError("template labels " + path.string() + ": " + what);
}

}  // namespace

SegmentGirths SegmentGirths::ScaledGirths(double s) const {
  SegmentGirths scaled = *this;
  for (SegmentGirth& g : scaled.bone) {
    g.near_width *= s;
    g.near_thickness *= s;
    g.far_width *= s;
    g.far_thickness *= s;
  }
  return scaled;
}

bool SegmentGirths::IsValid(std::string* why) const {
  for (int b = 0; b < kNumBones; ++b) {
    const SegmentGirth& g = bone[b];
    const std::pair<const char*, double> values[] = {{"near_width", g.near_width},
                                                     {"near_thickness", g.near_thickness},
                                                     {"far_width", g.far_width},
                                                     {"far_thickness", g.far_thickness}};
    for (const auto& [name, value] : values) {
      if (!(value > 0.0) || !(value < 1.0)) {
        if (why) {
          *why = "segment girths: " + std::string(BoneName(b)) + " " + name +
                 " must be in (0, 1) m, got " + std::to_string(value);
        }
        return false;
      }
    }
  }
  return true;
}

bool TemplateOptions::IsValid(std::string* why) const {
  if (rings < 4 || rings > 1000) {
    if (why) *why = "template options: rings must be in [4, 1000], got " + std::to_string(rings);
    return false;
  }
  if (around < 8 || around > 1000) {
    if (why) *why = "template options: around must be in [8, 1000], got " + std::to_string(around);
    return false;
  }
  return true;
}

TemplateBody::TemplateBody(const BodyShape& shape, const SegmentGirths& girths,
                           const TemplateOptions& options)
    : skeleton_(shape), girths_(girths), options_(options) {
  std::string why;
  if (!girths.IsValid(&why) || !options.IsValid(&why)) throw InputError(why);
  const std::array<SegmentLayout, kNumBones> layouts = MakeLayouts(shape, girths);
  for (int bone = 0; bone < kNumBones; ++bone) {
    const SegmentLayout& l = layouts[bone];
    if (!(l.start + l.near_cap < l.end - l.far_cap)) {
      // The caps are clamped so that this cannot happen.
      throw std::logic_error("template body: the " + std::string(BoneName(bone)) +
                             " segment has no length between its caps");
    }
  }

  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  for (int bone = 0; bone < kNumBones; ++bone) {
    const std::size_t v0 = vertices.size(), f0 = triangles.size();
    AppendSegment(layouts[bone], options, &vertices, &triangles);
    vertex_bone_.insert(vertex_bone_.end(), vertices.size() - v0, bone);
    triangle_bone_.insert(triangle_bone_.end(), triangles.size() - f0, bone);
    axes_[bone] = layouts[bone].axis;
  }

  const int nv = static_cast<int>(vertices.size());
  const int nf = static_cast<int>(triangles.size());
  bone_frame_.resize(nv, 3);
  axial_.resize(nv, 3);
  radial_.resize(nv, 3);
  zero_pose_mesh_.V.resize(nv, 3);
  zero_pose_mesh_.F.resize(nf, 3);
  const auto world_from_bone = skeleton_.WorldFromBone(TPose());
  for (int v = 0; v < nv; ++v) {
    const int bone = vertex_bone_[v];
    Eigen::Vector3d axial, radial;
    SplitAlongAxis(vertices[v], axes_[bone], &axial, &radial);
    bone_frame_.row(v) = vertices[v].transpose();
    axial_.row(v) = axial.transpose();
    radial_.row(v) = radial.transpose();
    zero_pose_mesh_.V.row(v) = (world_from_bone[bone] * vertices[v]).transpose();
  }
  for (int f = 0; f < nf; ++f) zero_pose_mesh_.F.row(f) = triangles[f].transpose();

  for (int bone = 0; bone < kNumBones; ++bone) {
    const int parent = kBoneParent[bone];
    if (parent < 0) {
      offset_axial_[bone] = skeleton_.offsets()[bone];
      offset_radial_[bone].setZero();
    } else {
      SplitAlongAxis(skeleton_.offsets()[bone], axes_[parent], &offset_axial_[bone],
                     &offset_radial_[bone]);
    }
  }
}

Vertices TemplateBody::Pose(const PoseVector& pose) const {
  const auto world_from_bone = skeleton_.WorldFromBone(pose);
  Vertices posed(num_vertices(), 3);
  PoseVertices<double>(world_from_bone, posed.data());
  return posed;
}

Mesh TemplateBody::ReferenceMesh(const PoseVector& rest_pose) const {
  return Mesh{Pose(rest_pose), zero_pose_mesh_.F};
}

void WriteTemplateLabels(const std::filesystem::path& path, const TemplateBody& body) {
  nlohmann::json json;
  json["version"] = 1;
  nlohmann::json bones = nlohmann::json::array();
  for (int bone = 0; bone < kNumBones; ++bone) bones.push_back(std::string(BoneName(bone)));
  json["bones"] = std::move(bones);
  json["triangle_bone"] = body.triangle_bone();
  // Through a temporary file beside the target, renamed into place: a crash
  // never leaves a half-written file under the final name.
  const std::filesystem::path temporary(path.string() + ".tmp");
  {
    std::ofstream out(temporary);
    if (!out) Fail(path, "cannot open " + temporary.string() + " for writing");
    out << json.dump() << '\n';
    if (!out) Fail(path, "write failed");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) Fail(path, "cannot rename the temporary file into place: " + ec.message());
}

std::vector<int> ReadTemplateLabels(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) Fail(path, "cannot open");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& error) {
    Fail(path, std::string("malformed JSON: ") + error.what());
  }
  if (!json.is_object()) Fail(path, "expected a JSON object");
  if (!json.contains("version")) Fail(path, "missing key \"version\"");
  if (!json["version"].is_number_integer() || json["version"].get<long long>() != 1)
    Fail(path, "key \"version\": expected 1, got " + json["version"].dump());

  if (!json.contains("bones") || !json["bones"].is_array())
    Fail(path, "key \"bones\": expected a list of bone names");
  const nlohmann::json& names = json["bones"];
  std::vector<int> bone_of_label;
  std::set<int> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string where = "\"bones\"[" + std::to_string(i) + "]";
    if (!names[i].is_string()) Fail(path, where + ": expected a bone name");
    const std::string name = names[i].get<std::string>();
    const int bone = BoneFromName(name);
    if (bone < 0 || BoneName(bone) != name) Fail(path, where + ": unknown bone \"" + name + "\"");
    if (!seen.insert(bone).second) Fail(path, where + ": bone \"" + name + "\" listed twice");
    bone_of_label.push_back(bone);
  }

  if (!json.contains("triangle_bone") || !json["triangle_bone"].is_array())
    Fail(path, "key \"triangle_bone\": expected a list of labels");
  const nlohmann::json& labels = json["triangle_bone"];
  std::vector<int> triangle_bone;
  triangle_bone.reserve(labels.size());
  for (std::size_t f = 0; f < labels.size(); ++f) {
    const nlohmann::json& label = labels[f];
    if (!label.is_number_integer() || label.get<long long>() < 0 ||
        label.get<long long>() >= static_cast<long long>(bone_of_label.size())) {
      Fail(path, "\"triangle_bone\"[" + std::to_string(f) +
                     "]: expected an index into \"bones\" (0.." +
                     std::to_string(static_cast<long long>(bone_of_label.size()) - 1) + "), got " +
                     label.dump());
    }
    triangle_bone.push_back(bone_of_label[label.get<long long>()]);
  }
  return triangle_bone;
}

std::vector<int> TemplateMarkerTriangles(const std::vector<int>& triangle_bone, int per_segment) {
  if (per_segment < 1) throw InputError("markers per segment must be positive");
  std::array<std::vector<int>, kNumBones> by_bone;
  for (int t = 0; t < static_cast<int>(triangle_bone.size()); ++t)
    by_bone.at(triangle_bone[t]).push_back(t);
  std::vector<int> markers;
  for (const std::vector<int>& triangles : by_bone) {
    const std::size_t n = std::min<std::size_t>(per_segment, triangles.size());
    if (n == 0) continue;
    const std::size_t stride = triangles.size() / n;
    // Triangles are listed ring by ring: evenly spaced picks go along the
    // segment, and a shifting offset within each stride goes around it.
    for (std::size_t i = 0; i < n; ++i) markers.push_back(triangles[i * stride + (5 * i) % stride]);
  }
  return markers;
}

}  // namespace scanimate::tracking
