#pragma once
// Internal to sim: the implicit body of GeneratePerson. Ellipsoids and
// tapered capsules (elliptic cross-sections) attached to the template
// skeleton's bones in the rest pose, smooth-unioned in a fixed order, plus a
// small surface detail term (bumps and fabric-like wrinkles).
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "implicit_mesher.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::sim::internal {

// Girth multipliers per body region (1 = the average adult, after scaling by
// height / 1.75 m).
struct Girths {
  double head = 1, neck = 1, shoulders = 1, chest_width = 1, chest_depth = 1, waist_width = 1,
         waist_depth = 1, belly = 1, hip_width = 1, hip_depth = 1, buttocks = 1, upper_arm = 1,
         forearm = 1, hand = 1, thigh = 1, calf = 1, foot = 1, muscle = 1;
};

struct BodyPrimitive {
  enum class Kind { kEllipsoid, kCapsule };
  Kind kind = Kind::kEllipsoid;
  int bone = 0;
  double blend = 0.02;  // smooth-union radius with the primitives before it
  // Ellipsoid: centre, radii along the rows of local_from_world.
  // Capsule: ends a (origin) and a + length * row 0 of local_from_world,
  // radii ra, rb, cross-section scales along rows 1 and 2.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d local_from_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d radii = Eigen::Vector3d::Ones();
  double length = 0, ra = 0, rb = 0, scale1 = 1, scale2 = 1;
  Eigen::Vector3d bound_centre = Eigen::Vector3d::Zero();
  double bound_radius = 0;

  double Distance(const Eigen::Vector3d& p) const;
};

class BodyField : public ImplicitField {
 public:
  // `girth_scale`: metres multiplier of the reference girths (height / 1.75);
  // `min_radius`: no part is thinner than this (keeps thin parts above the
  // grid spacing); `detail_seed` varies the surface detail.
  BodyField(const tracking::BodyShape& shape, const tracking::PoseVector& rest_pose,
            const Girths& girths, double girth_scale, double min_radius, std::uint32_t detail_seed);

  bool EvaluateBlock(const Eigen::Vector3d& centre, double radius,
                     const std::vector<Eigen::Vector3d>& points, std::vector<float>* values,
                     float* constant) const override;

  // The field at p (all primitives).
  double Value(const Eigen::Vector3d& p) const;
  // Per bone: the smallest distance from p to that bone's primitives (no
  // blending, no detail); +infinity for bones without primitives.
  std::array<double, tracking::kNumBones> BoneDistances(const Eigen::Vector3d& p) const;
  // Box containing the surface.
  Eigen::AlignedBox3d Bounds() const { return bounds_; }
  const std::vector<BodyPrimitive>& primitives() const { return primitives_; }

 private:
  double Detail(const Eigen::Vector3d& p) const;
  double Union(const Eigen::Vector3d& p, const std::vector<int>& active) const;

  std::vector<BodyPrimitive> primitives_;
  double max_blend_ = 0;
  Eigen::AlignedBox3d bounds_;

  struct Wave {
    Eigen::Vector3d k;  // wave vector (rad/m)
    double phase = 0, amplitude = 0;
  };
  std::vector<Wave> bumps_;
  struct WrinkleZone {
    Eigen::Vector3d centre, axis, across;  // axis: wrinkle normal direction
    double radius = 0, wavelength = 0, amplitude = 0, phase = 0;
  };
  std::vector<WrinkleZone> wrinkles_;
  double detail_bound_ = 0;  // bound on |Detail|
};

}  // namespace scanimate::sim::internal
