#pragma once
// The template body (Carranza et al. 2003; DESIGN.md "The template body"):
// sixteen separate closed surface segments, each rigidly attached to one bone
// of the skeleton (skeleton.h). The template mesh is the union of the
// segments; every triangle and vertex carries its segment's label (= bone
// index, BoneName gives the text). Neighbouring segments overlap a little at
// the joints (the child's rounded near end reaches into its parent), so a
// bent joint shows no gap; segments that are not parent and child do not
// touch in the zero pose.
//
// Each segment is a rounded frustum along its bone: elliptical (or
// superelliptical) cross-sections whose half-widths go linearly from the
// near-end girth to the far-end girth, closed at both ends by ellipsoidal
// caps that end in a single pole vertex. Cross-section axes, per bone, in the
// bone frame (zero pose = world orientation):
//   pelvis, abdomen, chest, head (along +y): width = x, thickness = z
//   arms, hands (along +x left, -x right):    width = z, thickness = y
//   thighs, shanks (along -y):                width = x, thickness = z
//   feet (along +z, heel to toe):             width = x, thickness = y
//                                             (half height; the sole is flat
//                                             on the floor)
// The head's pole is the top of the head, the hands' far poles are the hand
// tips and the feet reach from heel to toe tip, so the zero-pose mesh spans
// exactly the skeleton's height and arm span.
//
// The template as retarget input (retarget/retargeter.h): the template
// reference mesh is ReferenceMesh(rest_pose) (typically the zero pose, i.e.
// zero_pose_mesh()), and every posed template passed to Retargeter::Deform is
// Pose(pose): the same vertices in the same order, the same triangles
// (zero_pose_mesh().F). Since the mesh has 16 connected components, a target
// built from the template itself needs a marker on every segment.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "scanimate/core/mesh.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::tracking {

// Cross-section half-widths of one segment (metres) at its near end (the
// joint) and its far end (the next joint, or the tip); see the axes above.
struct SegmentGirth {
  double near_width = 0.05;
  double near_thickness = 0.05;
  double far_width = 0.05;
  double far_thickness = 0.05;
};

// Girths of all 16 segments, indexed by bone. The defaults fit the default
// BodyShape (a 1.75 m adult); for a BodyShape scaled to another height h,
// use SegmentGirths().ScaledGirths(h / 1.75).
struct SegmentGirths {
  std::array<SegmentGirth, kNumBones> bone = {{
      // near_width, near_thickness, far_width, far_thickness
      {0.165, 0.105, 0.140, 0.095},  // pelvis: hips to waist
      {0.135, 0.092, 0.145, 0.100},  // abdomen
      {0.140, 0.097, 0.180, 0.105},  // chest: lower ribs to shoulders
      {0.072, 0.090, 0.080, 0.100},  // head: jaw to crown
      {0.052, 0.050, 0.045, 0.042},  // left upper arm
      {0.042, 0.040, 0.030, 0.022},  // left forearm
      {0.045, 0.016, 0.042, 0.012},  // left hand: flat
      {0.052, 0.050, 0.045, 0.042},  // right upper arm
      {0.042, 0.040, 0.030, 0.022},  // right forearm
      {0.045, 0.016, 0.042, 0.012},  // right hand
      {0.080, 0.085, 0.058, 0.058},  // left thigh
      {0.055, 0.056, 0.035, 0.035},  // left shank
      {0.035, 0.050, 0.045, 0.020},  // left foot: heel (tall) to toe (low)
      {0.080, 0.085, 0.058, 0.058},  // right thigh
      {0.055, 0.056, 0.035, 0.035},  // right shank
      {0.035, 0.050, 0.045, 0.020},  // right foot
  }};

  const SegmentGirth& operator[](Bone b) const { return bone[static_cast<int>(b)]; }
  SegmentGirth& operator[](Bone b) { return bone[static_cast<int>(b)]; }

  // Every girth multiplied by s.
  SegmentGirths ScaledGirths(double s) const;
  // Every girth in (0, 1) m.
  bool IsValid(std::string* why) const;
};

struct TemplateOptions {
  // Vertex rings per segment from pole to pole, the two poles not counted
  // (at least 2 on each cap, the rest along the segment's length).
  int rings = 12;
  // Vertices around each ring (at least 8).
  int around = 20;
  // Triangles per segment: 2 * around * rings (defaults: 480, 7680 in all);
  // vertices per segment: around * rings + 2.

  bool IsValid(std::string* why) const;
};

// Shape parameters a shape fitter differentiates: per bone a length scale
// and a girth scale relative to the shape the TemplateBody was built with
// (all ones = that shape). Scaling bone b maps every point p of its frame
// (its segment's vertices and its children's joints) to
//   length_scale[b] * (p . a) a + girth_scale[b] * (p - (p . a) a),
// a = the bone's segment axis. So a longer upper arm moves the elbow out and
// stretches the segment; a wider chest moves the shoulders apart; a thicker
// foot raises the ankle. The root (pelvis) joint sits at the zero-pose
// height that keeps the mean of the two soles on the floor.
// Arrays: kNumBones values each, in bone order.

class TemplateBody {
 public:
  // Throws InputError (the reason IsValid gives) when the shape, girths or
  // options are invalid.
  explicit TemplateBody(const BodyShape& shape = {}, const SegmentGirths& girths = {},
                        const TemplateOptions& options = {});

  TemplateBody(TemplateBody&&) noexcept = default;
  TemplateBody& operator=(TemplateBody&&) noexcept = default;
  TemplateBody(const TemplateBody&) = delete;
  TemplateBody& operator=(const TemplateBody&) = delete;

  const Skeleton& skeleton() const { return skeleton_; }
  const SegmentGirths& girths() const { return girths_; }
  const TemplateOptions& options() const { return options_; }

  // The union of the 16 segments in the zero pose (T-pose): V #V by 3 world
  // positions, F #F by 3, 16 connected components, each closed, manifold and
  // counter-clockwise from outside. Segment b's vertices and triangles are
  // contiguous and in bone order.
  const Mesh& zero_pose_mesh() const { return zero_pose_mesh_; }
  int num_vertices() const { return static_cast<int>(vertex_bone_.size()); }
  int num_triangles() const { return static_cast<int>(triangle_bone_.size()); }
  // #F labels: the bone (segment) of each triangle.
  const std::vector<int>& triangle_bone() const { return triangle_bone_; }
  // #V labels: the bone (segment) of each vertex.
  const std::vector<int>& vertex_bone() const { return vertex_bone_; }
  // #V by 3: each vertex in its bone's frame (the built shape).
  const Vertices& bone_frame_vertices() const { return bone_frame_; }
  // Segment axis of each bone, in its frame (unit).
  const std::array<Eigen::Vector3d, kNumBones>& segment_axes() const { return axes_; }

  // Posed template vertices (#V by 3, same order and connectivity as
  // zero_pose_mesh()): each segment moved rigidly by its bone's transform.
  Vertices Pose(const PoseVector& pose) const;
  // {Pose(rest_pose), zero_pose_mesh().F}: the template reference mesh for
  // the retarget core, whose posed templates are Pose(pose).
  Mesh ReferenceMesh(const PoseVector& rest_pose) const;

  // Posed vertices for given bone transforms (e.g. ComputeWorldFromBone on
  // Jets): out_xyz receives 3 * num_vertices() values, row-major (x, y, z per
  // vertex).
  template <typename T>
  void PoseVertices(const std::array<RigidTransform<T>, kNumBones>& world_from_bone,
                    T* out_xyz) const {
    for (int v = 0; v < num_vertices(); ++v) {
      const Eigen::Matrix<T, 3, 1> x = PoseVertex(v, world_from_bone);
      out_xyz[3 * v + 0] = x[0];
      out_xyz[3 * v + 1] = x[1];
      out_xyz[3 * v + 2] = x[2];
    }
  }
  // One posed vertex (for costs on a subset of the vertices).
  template <typename T>
  Eigen::Matrix<T, 3, 1> PoseVertex(
      int vertex, const std::array<RigidTransform<T>, kNumBones>& world_from_bone) const {
    const RigidTransform<T>& transform = world_from_bone[vertex_bone_[vertex]];
    Eigen::Matrix<T, 3, 1> p;
    for (int i = 0; i < 3; ++i) p[i] = T(bone_frame_(vertex, i));
    return transform * p;
  }

  // --- Shape parameters (see the comment above the class) ---

  // Bone-frame position of `vertex` with its bone scaled by (length_scale,
  // girth_scale); (1, 1) gives bone_frame_vertices().row(vertex).
  template <typename T>
  Eigen::Matrix<T, 3, 1> ScaledBoneFrameVertex(int vertex, const T& length_scale,
                                               const T& girth_scale) const {
    Eigen::Matrix<T, 3, 1> p;
    for (int i = 0; i < 3; ++i)
      p[i] = T(axial_(vertex, i)) * length_scale + T(radial_(vertex, i)) * girth_scale;
    return p;
  }

  // Bone offsets (as ComputeBoneOffsets, the input of ComputeWorldFromBone)
  // of the scaled skeleton; all scales one give skeleton().offsets().
  template <typename T>
  std::array<Eigen::Matrix<T, 3, 1>, kNumBones> ScaledBoneOffsets(const T* length_scale,
                                                                  const T* girth_scale) const {
    std::array<Eigen::Matrix<T, 3, 1>, kNumBones> offsets;
    for (int bone = 1; bone < kNumBones; ++bone) {
      const int parent = kBoneParent[bone];
      for (int i = 0; i < 3; ++i) {
        offsets[bone][i] = T(offset_axial_[bone][i]) * length_scale[parent] +
                           T(offset_radial_[bone][i]) * girth_scale[parent];
      }
    }
    // Zero-pose pelvis height: hip drop, thigh, shank and ankle height (the
    // sole is at -ankle_height across the foot's axis), mean of both legs.
    const BodyShape& s = skeleton_.shape();
    T leg_sum = T(0.0);
    for (Bone thigh : {Bone::kLeftThigh, Bone::kRightThigh}) {
      const int t = static_cast<int>(thigh);
      leg_sum += length_scale[t] * T(s.thigh_length) + length_scale[t + 1] * T(s.shank_length) +
                 girth_scale[t + 2] * T(s.ankle_height);
    }
    offsets[kRootBone] = Eigen::Matrix<T, 3, 1>(
        T(0.0), T(s.hip_drop) * length_scale[kRootBone] + T(0.5) * leg_sum, T(0.0));
    return offsets;
  }

  // Posed vertices as a function of pose (kNumDofs) and shape (kNumBones
  // length scales, kNumBones girth scales): out_xyz receives 3 *
  // num_vertices() values. All scales one: PoseVertices of the built shape.
  template <typename T>
  void PoseScaledVertices(const T* pose, const T* length_scale, const T* girth_scale,
                          T* out_xyz) const {
    std::array<RigidTransform<T>, kNumBones> world_from_bone;
    ComputeWorldFromBone<T>(ScaledBoneOffsets(length_scale, girth_scale), pose, &world_from_bone);
    for (int v = 0; v < num_vertices(); ++v) {
      const int bone = vertex_bone_[v];
      const Eigen::Matrix<T, 3, 1> x =
          world_from_bone[bone] * ScaledBoneFrameVertex(v, length_scale[bone], girth_scale[bone]);
      out_xyz[3 * v + 0] = x[0];
      out_xyz[3 * v + 1] = x[1];
      out_xyz[3 * v + 2] = x[2];
    }
  }

 private:
  Skeleton skeleton_;
  SegmentGirths girths_;
  TemplateOptions options_;
  Mesh zero_pose_mesh_;
  std::vector<int> triangle_bone_;
  std::vector<int> vertex_bone_;
  Vertices bone_frame_;  // #V by 3
  // bone_frame_ split along / across the segment axis: bone_frame_ = axial_ + radial_.
  Vertices axial_;
  Vertices radial_;
  std::array<Eigen::Vector3d, kNumBones> axes_;
  // skeleton offsets split along / across the parent's segment axis.
  BoneOffsets offset_axial_;
  BoneOffsets offset_radial_;
};

// --- The segment labels file (docs/template.md) ---
//
//   {"version": 1, "bones": ["pelvis", ...], "triangle_bone": [0, 0, ...]}
//
// "bones": the label names, in label order; "triangle_bone": per template
// triangle its label (an index into "bones").
void WriteTemplateLabels(const std::filesystem::path& path, const TemplateBody& body);

// Per triangle, its bone index in this program's numbering (the file's names
// mapped through BoneFromName, so a file listing the bones in another order
// reads the same). Throws InputError naming the file and the key or element
// at fault: unreadable file, malformed JSON, version other than 1, "bones"
// not a list of distinct bone names, a label that is not an integer index
// into "bones".
std::vector<int> ReadTemplateLabels(const std::filesystem::path& path);

// `per_segment` triangles of every segment, spread evenly through its
// triangle list (so along and around it): marker candidates for suggested
// correspondences. triangle_bone: the template's labels (#F), as
// TemplateBody::triangle_bone() or ReadTemplateLabels give them.
std::vector<int> TemplateMarkerTriangles(const std::vector<int>& triangle_bone, int per_segment);

}  // namespace scanimate::tracking
