#pragma once
// Generated test shapes: tubes, articulated chain templates and their motion,
// subdivision, and real bodies from ../shared/data prepared as scans. They
// feed the retarget tests, benchmarks and the demo (the full simulated studio
// builds on them).
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "scanimate/core/mesh.h"

namespace scanimate::sim {

// A closed (capped, genus-0, manifold) tube along +x from x=0 to x=length,
// radius `radius`, `rings` + 1 vertex rings along its length, `around`
// vertices per ring, each cap closed by a fan around a centre vertex.
// Triangles: 2 * rings * around + 2 * around.
Mesh MakeTube(double radius, double length, int rings, int around);

// Closed tube sized to about `target_triangles` triangles with roughly
// square quads (rings and around chosen from the aspect ratio).
Mesh MakeTubeWithTriangles(double radius, double length, int target_triangles);

// Carranza-style articulated template in miniature: `segments` separate closed
// tubes laid end to end along +x, each segment_length long, joint j between
// segment j and j+1 at x = (j+1) * segment_length.
struct ChainTemplate {
  Mesh mesh;                            // union of the segments
  std::vector<int> triangle_segment;    // per triangle: its segment 0..segments-1
  std::vector<int> vertex_segment;      // per vertex: its segment
  std::vector<Eigen::Vector3d> joints;  // segments - 1 joint positions (reference pose)
  int num_segments = 0;
};
ChainTemplate MakeChainTemplate(int segments, double segment_length, double radius,
                                int rings_per_segment, int around);

// One pose of a chain: rotation of each joint (segments - 1 of them, each
// relative to its parent segment, about the joint position) and a rigid root
// transform applied to the whole chain afterwards.
struct ChainPose {
  std::vector<Eigen::Quaterniond> joint_rotations;
  Eigen::Quaterniond root_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d root_translation = Eigen::Vector3d::Zero();
};
// Posed vertices (same order as chain.mesh.V): segment i moves rigidly by the
// composition of root and joints 0..i-1.
Vertices PoseChain(const ChainTemplate& chain, const ChainPose& pose);

// A smooth, deterministic snake-like motion: `frames` poses at `fps`, every
// joint waving up to `max_angle_rad` about axes perpendicular to the chain,
// with a slow root turn and drift.
std::vector<ChainPose> GenerateChainMotion(int segments, int frames, double fps,
                                           double max_angle_rad, unsigned seed);

// Loop subdivision, `levels` times (each multiplies the triangle count by 4).
// Original vertices keep their indices (first #V rows); new ones follow.
Mesh LoopSubdivide(const Mesh& mesh, int levels);

// A smooth non-rigid deformation of any mesh for driving tests and benchmarks
// on real meshes: rotations that vary smoothly with position (a twist about
// the vertical axis growing with height plus a bend), phase `t` in [0, 1].
Vertices SmoothWarp(const Vertices& V, double t);

// The MakeHuman hm08 base mesh's closed `body` group (helper geometry
// dropped, vertex order kept, quads split), scaled from decimetres to metres,
// then Loop-subdivided `levels` times. Throws InputError naming the file when
// it is missing or malformed.
Mesh LoadMakeHumanBody(const std::filesystem::path& base_obj, int levels);

}  // namespace scanimate::sim
