#include "body_field.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace scanimate::sim::internal {
using tracking::BodyShape;
using tracking::Bone;
using tracking::kNumBones;
using tracking::PoseVector;
using tracking::Skeleton;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Assumed bound on the field's Lipschitz constant for block culling (the
// ellipsoid distance is an approximation that can exceed 1 slightly).
constexpr double kLipschitz = 2.0;

// Polynomial smooth minimum (blend radius k).
double SmoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// Distance-like function of a sphere-swept cone along +x from 0 to `length`
// with radii r1, r2 (Quilez's round cone), at axial coordinate x and radial
// distance r.
double RoundCone(double x, double r, double r1, double r2, double length) {
  if (length < 1e-9) return std::hypot(x, r) - std::max(r1, r2);
  const double b = (r1 - r2) / length;
  const double a = std::sqrt(std::max(1.0 - b * b, 1e-6));
  const double k = -b * r + a * x;
  if (k < 0.0) return std::hypot(x, r) - r1;
  if (k > a * length) return std::hypot(x - length, r) - r2;
  return a * r + b * x - r1;
}

// Uniform in [-1, 1] from a 32-bit generator, the same on every platform.
double Uniform(std::mt19937& rng) { return 2.0 * (rng() / 4294967296.0) - 1.0; }

}  // namespace

double BodyPrimitive::Distance(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = local_from_world * (p - origin);
  if (kind == Kind::kEllipsoid) {
    const double k0 = q.cwiseQuotient(radii).norm();
    const double k1 = q.cwiseQuotient(radii.cwiseProduct(radii)).norm();
    if (k1 < 1e-12) return -radii.minCoeff();
    return k0 * (k0 - 1.0) / k1;
  }
  const double y = q.y() / scale1, z = q.z() / scale2;
  return RoundCone(q.x(), std::hypot(y, z), ra, rb, length) * std::min(scale1, scale2);
}

BodyField::BodyField(const BodyShape& shape, const PoseVector& rest_pose, const Girths& girth,
                     double g, double min_radius, std::uint32_t detail_seed) {
  const Skeleton skeleton(shape);
  const auto world_from_bone = skeleton.WorldFromBone(rest_pose);
  const double r_min = min_radius;

  auto add_ellipsoid = [&](Bone bone, const Eigen::Vector3d& centre, const Eigen::Vector3d& radii,
                           double blend) {
    const auto& T = world_from_bone[static_cast<int>(bone)];
    BodyPrimitive p;
    p.kind = BodyPrimitive::Kind::kEllipsoid;
    p.bone = static_cast<int>(bone);
    p.blend = blend;
    p.origin = T * centre;
    p.local_from_world = T.rotation.transpose();
    p.radii = radii.cwiseMax(r_min);
    p.bound_centre = p.origin;
    p.bound_radius = p.radii.maxCoeff();
    primitives_.push_back(p);
  };
  // Tapered capsule from a to b (bone frame) with radii ra, rb; the
  // cross-section is stretched by scale1 along `reference` (made
  // perpendicular to the axis) and by scale2 across both.
  auto add_capsule = [&](Bone bone, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double ra,
                         double rb, double blend, const Eigen::Vector3d& reference,
                         double scale1 = 1.0, double scale2 = 1.0) {
    const auto& T = world_from_bone[static_cast<int>(bone)];
    BodyPrimitive p;
    p.kind = BodyPrimitive::Kind::kCapsule;
    p.bone = static_cast<int>(bone);
    p.blend = blend;
    p.origin = T * a;
    const Eigen::Vector3d end = T * b;
    p.length = (end - p.origin).norm();
    const Eigen::Vector3d u = (end - p.origin) / std::max(p.length, 1e-12);
    Eigen::Vector3d v = T.rotation * reference;
    v = (v - v.dot(u) * u).normalized();
    const Eigen::Vector3d w = u.cross(v);
    p.local_from_world.row(0) = u.transpose();
    p.local_from_world.row(1) = v.transpose();
    p.local_from_world.row(2) = w.transpose();
    p.scale1 = scale1;
    p.scale2 = scale2;
    const double min_scale = std::min(scale1, scale2);
    p.ra = std::max(ra, r_min / min_scale);
    p.rb = std::max(rb, r_min / min_scale);
    p.bound_centre = 0.5 * (p.origin + end);
    p.bound_radius = 0.5 * p.length + std::max(p.ra, p.rb) * std::max(scale1, scale2);
    primitives_.push_back(p);
  };
  using V3 = Eigen::Vector3d;
  const V3 kX = V3::UnitX(), kY = V3::UnitY(), kZ = V3::UnitZ();

  const double shw = shape.shoulder_half_width, sh = shape.shoulder_height;
  const double al = shape.abdomen_length, cl = shape.chest_length, hl = shape.head_length;
  const double mu = girth.muscle;

  // Pelvis: hips, lower belly, buttocks.
  add_ellipsoid(Bone::kPelvis, V3(0, -0.02, -0.005) * g,
                V3(0.165 * girth.hip_width, 0.115, 0.105 * girth.hip_depth) * g, 0.03 * g);
  add_ellipsoid(Bone::kPelvis, V3(0, 0.02, 0.02) * g,
                V3(0.14 * girth.waist_width, 0.09, 0.085 * girth.waist_depth) * g, 0.04 * g);
  for (double s : {1.0, -1.0}) {
    add_ellipsoid(Bone::kPelvis, V3(s * 0.068, -0.065, -0.05 * girth.hip_depth) * g,
                  V3(0.075, 0.085, 0.07) * (g * girth.buttocks), 0.03 * g);
  }
  // Abdomen: waist and belly.
  add_ellipsoid(Bone::kAbdomen, V3(0, 0.45 * al, -0.005 * g),
                V3(0.135 * g * girth.waist_width, 0.65 * al, 0.092 * g * girth.waist_depth),
                0.05 * g);
  add_ellipsoid(Bone::kAbdomen, V3(0, 0.2 * al, 0.03 * g),
                V3(0.12 * g * girth.waist_width, 0.55 * al, 0.075 * g * girth.belly), 0.05 * g);
  // Chest: rib cage, upper back, pectorals, shoulder girdle, trapezius.
  add_ellipsoid(Bone::kChest, V3(0, 0.45 * cl, -0.005 * g),
                V3(0.83 * shw * girth.chest_width, 0.75 * cl, 0.105 * g * girth.chest_depth),
                0.05 * g);
  add_ellipsoid(Bone::kChest, V3(0, 0.55 * cl, -0.045 * g),
                V3(0.7 * shw * girth.chest_width, 0.6 * cl, 0.07 * g * girth.chest_depth),
                0.04 * g);
  for (double s : {1.0, -1.0}) {
    add_ellipsoid(Bone::kChest, V3(s * 0.36 * shw, 0.55 * cl, 0.06 * g * girth.chest_depth),
                  V3(0.075, 0.06, 0.045) * (g * std::sqrt(girth.chest_depth * mu)), 0.03 * g);
  }
  add_capsule(Bone::kChest, V3(-0.8 * shw, sh - 0.015 * g, -0.012 * g),
              V3(0.8 * shw, sh - 0.015 * g, -0.012 * g), 0.05 * g * girth.shoulders,
              0.05 * g * girth.shoulders, 0.04 * g, kY);
  for (double s : {1.0, -1.0}) {
    add_capsule(Bone::kChest, V3(s * 0.55 * shw, sh - 0.005 * g, -0.03 * g),
                V3(0, cl + 0.03 * g, -0.025 * g), 0.04 * g * girth.shoulders,
                0.045 * g * girth.neck, 0.04 * g, kZ);
  }
  // Head: neck, cranium, jaw, chin, nose, brow, ears. Sized by the head
  // length, so a child's head is relatively larger.
  const double q = hl / 0.24 * girth.head;
  add_capsule(Bone::kHead, V3(0, -0.08 * g, -0.01 * g), V3(0, 0.45 * hl, -0.015 * g),
              0.056 * g * girth.neck, 0.052 * g * girth.neck, 0.03 * g, kZ);
  add_ellipsoid(Bone::kHead, V3(0, hl - 0.113 * q, 0.0), V3(0.077, 0.113, 0.098) * q, 0.02 * g);
  add_ellipsoid(Bone::kHead, V3(0, hl - 0.175 * q, 0.03 * q), V3(0.058, 0.06, 0.065) * q, 0.03 * q);
  add_ellipsoid(Bone::kHead, V3(0, hl - 0.215 * q, 0.068 * q), V3(0.025, 0.02, 0.02) * q,
                0.015 * q);
  add_ellipsoid(Bone::kHead, V3(0, hl - 0.125 * q, 0.098 * q), V3(0.012, 0.026, 0.018) * q,
                0.01 * q);
  add_capsule(Bone::kHead, V3(-0.04 * q, hl - 0.09 * q, 0.086 * q),
              V3(0.04 * q, hl - 0.09 * q, 0.086 * q), 0.012 * q, 0.012 * q, 0.012 * q, kY);
  for (double s : {1.0, -1.0}) {
    add_ellipsoid(Bone::kHead, V3(s * 0.077 * q, hl - 0.125 * q, -0.008 * q),
                  V3(0.012, 0.03, 0.019) * q, 0.008 * q);
  }
  // Arms.
  const double ua = shape.upper_arm_length, fa = shape.forearm_length, hand = shape.hand_length;
  for (double s : {1.0, -1.0}) {
    const bool left = s > 0;
    const Bone upper = left ? Bone::kLeftUpperArm : Bone::kRightUpperArm;
    const Bone fore = left ? Bone::kLeftForearm : Bone::kRightForearm;
    const Bone palm = left ? Bone::kLeftHand : Bone::kRightHand;
    const double gu = g * girth.upper_arm, gf = g * girth.forearm, gh = g * girth.hand;
    add_capsule(upper, V3(0, 0, 0), V3(s * ua, 0, 0), 0.05 * gu, 0.04 * gu, 0.03 * g, kY);
    add_ellipsoid(upper, V3(s * 0.035 * g, 0.012 * g, 0), V3(0.075, 0.055, 0.058) * gu, 0.03 * g);
    add_ellipsoid(upper, V3(s * 0.5 * ua, 0.004 * g, 0.016 * g),
                  V3(0.35 * ua, 0.033 * gu * mu, 0.031 * gu * mu), 0.02 * g);
    add_ellipsoid(upper, V3(s * 0.45 * ua, 0.006 * g, -0.018 * g),
                  V3(0.38 * ua, 0.034 * gu, 0.032 * gu), 0.02 * g);
    add_ellipsoid(fore, V3(0, 0, -0.006 * g), V3(0.04, 0.038, 0.04) * gf, 0.02 * g);
    add_capsule(fore, V3(0, 0, 0), V3(s * fa, 0, 0), 0.041 * gf, 0.027 * gf, 0.025 * g, kY, 0.85,
                1.08);
    add_ellipsoid(fore, V3(s * 0.3 * fa, 0.006 * g, 0.004 * g),
                  V3(0.35 * fa, 0.038 * gf * mu, 0.042 * gf * mu), 0.02 * g);
    // Hand: a mitten (palm, flat finger block) with a thumb toward +z (the
    // palms face down in the T-pose).
    add_ellipsoid(palm, V3(s * 0.28 * hand, 0, 0), V3(0.3 * hand, 0.02 * gh, 0.042 * gh),
                  0.015 * g);
    add_capsule(palm, V3(s * 0.5 * hand, -0.002 * g, 0), V3(s * (hand - 0.016 * gh), -0.006 * g, 0),
                0.016 * gh, 0.014 * gh, 0.015 * g, kY, 1.0, 2.4);
    add_capsule(palm, V3(s * 0.1 * hand, -0.008 * g, 0.028 * gh),
                V3(s * 0.32 * hand, -0.016 * g, 0.062 * gh), 0.0135 * gh, 0.0115 * gh, 0.02 * g,
                kY);
  }
  // Legs.
  const double tl = shape.thigh_length, sl = shape.shank_length;
  const double ah = shape.ankle_height, fl = shape.foot_length, heel = shape.heel_length;
  for (double s : {1.0, -1.0}) {
    const bool left = s > 0;
    const Bone thigh = left ? Bone::kLeftThigh : Bone::kRightThigh;
    const Bone shank = left ? Bone::kLeftShank : Bone::kRightShank;
    const Bone foot = left ? Bone::kLeftFoot : Bone::kRightFoot;
    const double gt = g * girth.thigh, gc = g * girth.calf, gf = g * girth.foot;
    add_capsule(thigh, V3(0, 0.03 * g, 0), V3(0, -tl, 0), 0.088 * gt, 0.055 * gt, 0.04 * g, kZ);
    add_ellipsoid(thigh, V3(0, -0.42 * tl, 0.022 * g),
                  V3(0.06 * gt * mu, 0.38 * tl, 0.052 * gt * mu), 0.03 * g);
    add_ellipsoid(thigh, V3(0, -0.5 * tl, -0.02 * g), V3(0.058 * gt, 0.35 * tl, 0.05 * gt),
                  0.03 * g);
    add_ellipsoid(shank, V3(0, 0.005 * g, 0.036 * g), V3(0.036, 0.04, 0.025) * g, 0.015 * g);
    add_capsule(shank, V3(0, 0.02 * g, 0), V3(0, -sl, 0), 0.05 * gc, 0.032 * gc, 0.03 * g, kZ);
    add_ellipsoid(shank, V3(0, -0.3 * sl, -0.024 * g),
                  V3(0.048 * gc * mu, 0.3 * sl, 0.046 * gc * mu), 0.03 * g);
    // Foot: ankle, sole (flat on the floor from heel to toe), ball, instep.
    add_ellipsoid(foot, V3(0, -0.005 * g, -0.005 * g), V3(0.034, 0.034, 0.038) * gf, 0.02 * g);
    const double heel_r = 0.034 * gf, toe_r = 0.022 * gf;
    add_capsule(foot, V3(0, -ah + 0.9 * heel_r, -heel + heel_r),
                V3(s * 0.012 * g, -ah + 0.9 * toe_r, fl - toe_r), heel_r, toe_r, 0.02 * g, kY, 0.9,
                1.35);
    add_ellipsoid(foot, V3(s * 0.006 * g, -ah + 0.024 * gf, 0.62 * fl), V3(0.045, 0.024, 0.05) * gf,
                  0.02 * g);
    add_capsule(foot, V3(0, -0.01 * g, 0.0), V3(0, -ah + 0.03 * gf, 0.55 * fl), 0.03 * gf,
                0.024 * gf, 0.025 * g, kX);
  }

  for (const auto& p : primitives_) max_blend_ = std::max(max_blend_, p.blend);

  // Surface detail: gentle bumps everywhere and fabric-like wrinkles at the
  // waist band, elbows, knees and trouser hems.
  std::mt19937 rng(0x5eed0000u ^ detail_seed);
  for (int i = 0; i < 8; ++i) {
    Wave wave;
    Eigen::Vector3d direction(Uniform(rng), Uniform(rng), Uniform(rng));
    if (direction.norm() < 1e-3) direction = kY;
    const double wavelength = (0.085 + 0.035 * Uniform(rng)) * g;
    wave.k = direction.normalized() * (2.0 * kPi / wavelength);
    wave.phase = kPi * Uniform(rng);
    wave.amplitude = 0.0003 * g;
    bumps_.push_back(wave);
  }
  const auto joints = skeleton.JointPositions(rest_pose);
  auto joint = [&](Bone bone) { return joints[static_cast<int>(bone)]; };
  auto add_wrinkles = [&](const Eigen::Vector3d& centre, const Eigen::Vector3d& axis, double radius,
                          double wavelength, double amplitude) {
    WrinkleZone zone;
    zone.centre = centre;
    zone.axis = axis.normalized();
    zone.across = zone.axis.cross(std::abs(zone.axis.z()) < 0.9 ? kZ : kX).normalized();
    zone.radius = radius;
    zone.wavelength = wavelength;
    zone.amplitude = amplitude;
    zone.phase = kPi * Uniform(rng);
    wrinkles_.push_back(zone);
  };
  add_wrinkles(joint(Bone::kAbdomen), kY, 0.1 * g, 0.035 * g, 0.0018 * g);
  for (double s : {1.0, -1.0}) {
    const bool left = s > 0;
    const Bone fore = left ? Bone::kLeftForearm : Bone::kRightForearm;
    const Bone hand_bone = left ? Bone::kLeftHand : Bone::kRightHand;
    const Bone shank = left ? Bone::kLeftShank : Bone::kRightShank;
    const Bone foot = left ? Bone::kLeftFoot : Bone::kRightFoot;
    add_wrinkles(joint(fore), joint(hand_bone) - joint(fore), 0.06 * g, 0.03 * g, 0.0012 * g);
    add_wrinkles(joint(shank), joint(foot) - joint(shank), 0.07 * g, 0.032 * g, 0.0015 * g);
    add_wrinkles(joint(foot) + V3(0, 0.07 * g, 0), kY, 0.06 * g, 0.03 * g, 0.0012 * g);
  }
  detail_bound_ = 0;
  for (const auto& w : bumps_) detail_bound_ += w.amplitude;
  double wrinkle_max = 0;
  for (const auto& w : wrinkles_) wrinkle_max = std::max(wrinkle_max, w.amplitude);
  detail_bound_ += 2 * wrinkle_max;  // zones may overlap a little

  bounds_.setEmpty();
  for (const auto& p : primitives_) {
    const Eigen::Vector3d r =
        Eigen::Vector3d::Constant(p.bound_radius + max_blend_ + detail_bound_);
    bounds_.extend(p.bound_centre - r);
    bounds_.extend(p.bound_centre + r);
  }
}

double BodyField::Detail(const Eigen::Vector3d& p) const {
  double d = 0;
  for (const auto& w : bumps_) d += w.amplitude * std::sin(w.k.dot(p) + w.phase);
  for (const auto& z : wrinkles_) {
    const Eigen::Vector3d r = p - z.centre;
    const double falloff = r.squaredNorm() / (z.radius * z.radius);
    if (falloff > 9.0) continue;
    const double along = r.dot(z.axis), across = r.dot(z.across);
    const double phase = 2.0 * kPi * along / z.wavelength +
                         1.8 * std::sin(2.0 * kPi * across / (4.0 * z.wavelength)) + z.phase;
    d += z.amplitude * std::exp(-falloff) * std::sin(phase);
  }
  return d;
}

double BodyField::Union(const Eigen::Vector3d& p, const std::vector<int>& active) const {
  double u = kInf;
  for (int i : active) {
    const double d = primitives_[i].Distance(p);
    u = u == kInf ? d : SmoothMin(u, d, primitives_[i].blend);
  }
  return u;
}

double BodyField::Value(const Eigen::Vector3d& p) const {
  std::vector<int> all(primitives_.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return Union(p, all) + Detail(p);
}

bool BodyField::EvaluateBlock(const Eigen::Vector3d& centre, double radius,
                              const std::vector<Eigen::Vector3d>& points,
                              std::vector<float>* values, float* constant) const {
  const int n = static_cast<int>(primitives_.size());
  std::vector<double> at_centre(n);
  double nearest = kInf;
  for (int i = 0; i < n; ++i) {
    at_centre[i] = primitives_[i].Distance(centre);
    nearest = std::min(nearest, at_centre[i]);
  }
  const double slack = kLipschitz * radius;
  if (nearest - slack - max_blend_ - detail_bound_ > 0) {
    *constant = 1.0f;
    return false;
  }
  if (nearest + slack + detail_bound_ < 0) {
    *constant = -1.0f;
    return false;
  }
  // Primitives that can come within a blend radius of the nearest one
  // somewhere in the ball; the others change nothing there.
  std::vector<int> active;
  for (int i = 0; i < n; ++i) {
    if (at_centre[i] - slack < nearest + slack + 2 * max_blend_) active.push_back(i);
  }
  values->resize(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    (*values)[k] = static_cast<float>(Union(points[k], active) + Detail(points[k]));
  }
  return true;
}

std::array<double, kNumBones> BodyField::BoneDistances(const Eigen::Vector3d& p) const {
  std::array<double, kNumBones> d;
  d.fill(kInf);
  for (const auto& primitive : primitives_) {
    d[primitive.bone] = std::min(d[primitive.bone], primitive.Distance(p));
  }
  return d;
}

}  // namespace scanimate::sim::internal
