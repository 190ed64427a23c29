#include "scanimate/sim/shapes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <utility>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"

namespace scanimate::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// SmoothWarp's amplitudes at the top of the mesh. Twist and bend axes are
// perpendicular, so the composed rotation there is
// 2 * acos(cos(twist / 2) * cos(bend / 2)), about 59.5 degrees.
constexpr double kMaxTwistRad = 45.0 * kPi / 180.0;
constexpr double kMaxBendRad = 40.0 * kPi / 180.0;

std::uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

// One Loop subdivision step (Loop 1987, Warren's weights for even vertices;
// boundary and non-manifold edges use the crease rules).
Mesh LoopSubdivideOnce(const Mesh& mesh) {
  const Vertices& V = mesh.V;
  const Triangles& F = mesh.F;
  const int num_vertices = static_cast<int>(V.rows());
  const int num_faces = static_cast<int>(F.rows());

  // Half-edges sorted by undirected edge: equal keys are one edge.
  struct HalfEdge {
    std::uint64_t key;
    int face;
    int corner;  // the edge runs from F(face, corner) to F(face, corner + 1)
  };
  std::vector<HalfEdge> half_edges;
  half_edges.reserve(3 * static_cast<std::size_t>(num_faces));
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      half_edges.push_back({EdgeKey(F(f, k), F(f, (k + 1) % 3)), f, k});
    }
  }
  std::sort(half_edges.begin(), half_edges.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.key < y.key || (x.key == y.key && x.face < y.face);
  });

  // Per face corner: index of its edge; per edge: its end points, opposite
  // vertices and how many faces share it.
  std::vector<int> face_edge(3 * static_cast<std::size_t>(num_faces), -1);
  struct Edge {
    int a, b;
    int num_faces = 0;
    Eigen::Vector3d opposite_sum = Eigen::Vector3d::Zero();
  };
  std::vector<Edge> edges;
  edges.reserve(half_edges.size() / 2 + 1);
  for (std::size_t i = 0; i < half_edges.size(); ++i) {
    const HalfEdge& h = half_edges[i];
    if (i == 0 || h.key != half_edges[i - 1].key) {
      edges.push_back({static_cast<int>(h.key >> 32), static_cast<int>(h.key & 0xffffffffu)});
    }
    Edge& edge = edges.back();
    edge.num_faces += 1;
    edge.opposite_sum += V.row(F(h.face, (h.corner + 2) % 3)).transpose();
    face_edge[3 * static_cast<std::size_t>(h.face) + h.corner] = static_cast<int>(edges.size()) - 1;
  }
  const int num_edges = static_cast<int>(edges.size());

  Mesh out;
  out.V.resize(num_vertices + num_edges, 3);

  // Even (original) vertices.
  std::vector<int> valence(num_vertices, 0);
  std::vector<int> crease_valence(num_vertices, 0);
  Vertices neighbour_sum = Vertices::Zero(num_vertices, 3);
  Vertices crease_sum = Vertices::Zero(num_vertices, 3);
  for (const Edge& edge : edges) {
    valence[edge.a] += 1;
    valence[edge.b] += 1;
    neighbour_sum.row(edge.a) += V.row(edge.b);
    neighbour_sum.row(edge.b) += V.row(edge.a);
    if (edge.num_faces != 2) {
      crease_valence[edge.a] += 1;
      crease_valence[edge.b] += 1;
      crease_sum.row(edge.a) += V.row(edge.b);
      crease_sum.row(edge.b) += V.row(edge.a);
    }
  }
  for (int v = 0; v < num_vertices; ++v) {
    if (crease_valence[v] == 0 && valence[v] >= 3) {
      const int n = valence[v];
      const double beta = n == 3 ? 3.0 / 16.0 : 3.0 / (8.0 * n);
      out.V.row(v) = (1.0 - n * beta) * V.row(v) + beta * neighbour_sum.row(v);
    } else if (crease_valence[v] == 2) {
      out.V.row(v) = 0.75 * V.row(v) + 0.125 * crease_sum.row(v);
    } else {
      // Isolated, a corner where more than two creases meet, or a dangling
      // crease end: stays put.
      out.V.row(v) = V.row(v);
    }
  }

  // Odd (edge) vertices.
  for (int e = 0; e < num_edges; ++e) {
    const Edge& edge = edges[e];
    if (edge.num_faces == 2) {
      out.V.row(num_vertices + e) =
          0.375 * (V.row(edge.a) + V.row(edge.b)) + 0.125 * edge.opposite_sum.transpose();
    } else {
      out.V.row(num_vertices + e) = 0.5 * (V.row(edge.a) + V.row(edge.b));
    }
  }

  // Each triangle becomes three corner triangles and a centre one, all with
  // the parent's orientation.
  out.F.resize(4 * num_faces, 3);
  for (int f = 0; f < num_faces; ++f) {
    const int v0 = F(f, 0), v1 = F(f, 1), v2 = F(f, 2);
    const int m01 = num_vertices + face_edge[3 * static_cast<std::size_t>(f) + 0];
    const int m12 = num_vertices + face_edge[3 * static_cast<std::size_t>(f) + 1];
    const int m20 = num_vertices + face_edge[3 * static_cast<std::size_t>(f) + 2];
    out.F.row(4 * f + 0) << v0, m01, m20;
    out.F.row(4 * f + 1) << v1, m12, m01;
    out.F.row(4 * f + 2) << v2, m20, m12;
    out.F.row(4 * f + 3) << m01, m12, m20;
  }
  return out;
}

}  // namespace

Mesh MakeTube(double radius, double length, int rings, int around) {
  if (!(radius > 0) || !(length > 0) || rings < 1 || around < 3) {
    throw InputError("MakeTube: need radius > 0, length > 0, rings >= 1, around >= 3 (got " +
                     std::to_string(radius) + ", " + std::to_string(length) + ", " +
                     std::to_string(rings) + ", " + std::to_string(around) + ")");
  }
  Mesh mesh;
  const int ring_vertices = (rings + 1) * around;
  const int start_centre = ring_vertices;
  const int end_centre = ring_vertices + 1;
  mesh.V.resize(ring_vertices + 2, 3);
  for (int i = 0; i <= rings; ++i) {
    const double x = length * i / rings;
    for (int j = 0; j < around; ++j) {
      const double angle = 2.0 * kPi * j / around;
      mesh.V.row(i * around + j) << x, radius * std::cos(angle), radius * std::sin(angle);
    }
  }
  mesh.V.row(start_centre) << 0.0, 0.0, 0.0;
  mesh.V.row(end_centre) << length, 0.0, 0.0;

  // Around the ring, angle increases from +y towards +z; with x along the
  // tube, (d angle) x (d x) points outwards.
  mesh.F.resize(2 * rings * around + 2 * around, 3);
  int f = 0;
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < around; ++j) {
      const int a = i * around + j;
      const int b = i * around + (j + 1) % around;
      const int c = (i + 1) * around + j;
      const int d = (i + 1) * around + (j + 1) % around;
      mesh.F.row(f++) << a, b, d;
      mesh.F.row(f++) << a, d, c;
    }
  }
  for (int j = 0; j < around; ++j) {
    const int next = (j + 1) % around;
    mesh.F.row(f++) << start_centre, next, j;                                  // faces -x
    mesh.F.row(f++) << end_centre, rings * around + j, rings * around + next;  // faces +x
  }
  return mesh;
}

Mesh MakeTubeWithTriangles(double radius, double length, int target_triangles) {
  if (!(radius > 0) || !(length > 0) || target_triangles < 8) {
    throw InputError(
        "MakeTubeWithTriangles: need radius > 0, length > 0, target_triangles >= 8 (got " +
        std::to_string(radius) + ", " + std::to_string(length) + ", " +
        std::to_string(target_triangles) + ")");
  }
  // Square quads: 2 pi r / around = length / rings, so rings = k * around
  // with k = length / (2 pi r); triangles = 2 * around * (rings + 1).
  // Solve 2 k a^2 + 2 a - T = 0 for a, then try nearby integers.
  const double k = length / (2.0 * kPi * radius);
  const double t = target_triangles;
  const double a0 = (-2.0 + std::sqrt(4.0 + 8.0 * k * t)) / (4.0 * k);
  int best_rings = 1, best_around = 3;
  double best_cost = std::numeric_limits<double>::infinity();
  const int a_low = std::max(3, static_cast<int>(std::floor(a0)) - 3);
  const int a_high = std::max(a_low, static_cast<int>(std::ceil(a0)) + 3);
  for (int around = a_low; around <= a_high; ++around) {
    const int rings_guess = static_cast<int>(std::lround(t / (2.0 * around) - 1.0));
    for (int rings = std::max(1, rings_guess - 1); rings <= std::max(1, rings_guess + 1); ++rings) {
      const double triangles = 2.0 * around * (rings + 1);
      const double count_error = std::abs(triangles - t) / t;
      const double aspect =
          (length / rings) / (2.0 * kPi * radius / around);  // quad length / width
      const double cost = count_error + 0.01 * std::abs(std::log(aspect));
      if (cost < best_cost) {
        best_cost = cost;
        best_rings = rings;
        best_around = around;
      }
    }
  }
  return MakeTube(radius, length, best_rings, best_around);
}

ChainTemplate MakeChainTemplate(int segments, double segment_length, double radius,
                                int rings_per_segment, int around) {
  if (segments < 1) {
    throw InputError("MakeChainTemplate: need segments >= 1 (got " + std::to_string(segments) +
                     ")");
  }
  const Mesh tube = MakeTube(radius, segment_length, rings_per_segment, around);
  const int tube_vertices = static_cast<int>(tube.V.rows());
  const int tube_triangles = static_cast<int>(tube.F.rows());

  ChainTemplate chain;
  chain.num_segments = segments;
  chain.mesh.V.resize(segments * tube_vertices, 3);
  chain.mesh.F.resize(segments * tube_triangles, 3);
  chain.vertex_segment.resize(segments * tube_vertices);
  chain.triangle_segment.resize(segments * tube_triangles);
  for (int s = 0; s < segments; ++s) {
    Vertices moved = tube.V;
    moved.col(0).array() += s * segment_length;
    chain.mesh.V.middleRows(s * tube_vertices, tube_vertices) = moved;
    chain.mesh.F.middleRows(s * tube_triangles, tube_triangles) =
        tube.F.array() + s * tube_vertices;
    std::fill_n(chain.vertex_segment.begin() + s * tube_vertices, tube_vertices, s);
    std::fill_n(chain.triangle_segment.begin() + s * tube_triangles, tube_triangles, s);
  }
  for (int j = 0; j + 1 < segments; ++j) {
    chain.joints.emplace_back((j + 1) * segment_length, 0.0, 0.0);
  }
  return chain;
}

Vertices PoseChain(const ChainTemplate& chain, const ChainPose& pose) {
  if (static_cast<int>(pose.joint_rotations.size()) + 1 != chain.num_segments) {
    throw InputError("PoseChain: " + std::to_string(pose.joint_rotations.size()) +
                     " joint rotations for a chain of " + std::to_string(chain.num_segments) +
                     " segments");
  }
  // world_from_segment[i] = root * J_0 * ... * J_{i-1}, J_k rotating about
  // the reference position of joint k.
  std::vector<Eigen::Isometry3d> world_from_segment(chain.num_segments);
  Eigen::Isometry3d current = Eigen::Isometry3d::Identity();
  current.linear() = pose.root_rotation.normalized().toRotationMatrix();
  current.translation() = pose.root_translation;
  world_from_segment[0] = current;
  for (int k = 0; k + 1 < chain.num_segments; ++k) {
    const Eigen::Vector3d& joint = chain.joints[k];
    Eigen::Isometry3d about_joint = Eigen::Isometry3d::Identity();
    about_joint.linear() = pose.joint_rotations[k].normalized().toRotationMatrix();
    about_joint.translation() = joint - about_joint.linear() * joint;
    current = current * about_joint;
    world_from_segment[k + 1] = current;
  }
  Vertices posed(chain.mesh.V.rows(), 3);
  for (Eigen::Index v = 0; v < chain.mesh.V.rows(); ++v) {
    const Eigen::Vector3d p = chain.mesh.V.row(v).transpose();
    posed.row(v) = (world_from_segment[chain.vertex_segment[v]] * p).transpose();
  }
  return posed;
}

std::vector<ChainPose> GenerateChainMotion(int segments, int frames, double fps,
                                           double max_angle_rad, unsigned seed) {
  if (segments < 1 || frames < 0 || !(fps > 0)) {
    throw InputError("GenerateChainMotion: need segments >= 1, frames >= 0, fps > 0");
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
  std::uniform_real_distribution<double> wave_hz(0.3, 0.8);
  std::uniform_real_distribution<double> axis_hz(0.05, 0.2);

  // Joint k's rotation vector: max_angle * sin(wave) times a unit axis in the
  // y-z plane (perpendicular to the chain) that turns slowly. Both factors
  // are smooth in time, so the rotation is too, and its angle never exceeds
  // max_angle.
  struct JointWave {
    double wave_hz, wave_phase, axis_hz, axis_phase;
  };
  std::vector<JointWave> waves(segments - 1);
  for (JointWave& w : waves) {
    w.wave_hz = wave_hz(rng);
    w.wave_phase = phase(rng);
    w.axis_hz = axis_hz(rng);
    w.axis_phase = phase(rng);
  }
  const double root_turn_phase = phase(rng);
  const double root_sway_phase = phase(rng);

  std::vector<ChainPose> motion(frames);
  for (int i = 0; i < frames; ++i) {
    const double t = i / fps;
    ChainPose& pose = motion[i];
    pose.joint_rotations.reserve(waves.size());
    for (const JointWave& w : waves) {
      const double angle = max_angle_rad * std::sin(2.0 * kPi * w.wave_hz * t + w.wave_phase);
      const double psi = 2.0 * kPi * w.axis_hz * t + w.axis_phase;
      const Eigen::Vector3d axis(0.0, std::cos(psi), std::sin(psi));
      pose.joint_rotations.emplace_back(Eigen::AngleAxisd(angle, axis));
    }
    // Slow turn about the vertical (y) and a gentle drift along the chain
    // with a sideways sway.
    pose.root_rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
        0.3 * std::sin(2.0 * kPi * 0.07 * t + root_turn_phase), Eigen::Vector3d::UnitY()));
    pose.root_translation =
        Eigen::Vector3d(0.05 * t, 0.0, 0.1 * std::sin(2.0 * kPi * 0.1 * t + root_sway_phase));
  }
  return motion;
}

Mesh LoopSubdivide(const Mesh& mesh, int levels) {
  if (levels < 0) {
    throw InputError("LoopSubdivide: levels must be >= 0 (got " + std::to_string(levels) + ")");
  }
  Mesh current = mesh;
  for (int level = 0; level < levels; ++level) current = LoopSubdivideOnce(current);
  return current;
}

Vertices SmoothWarp(const Vertices& V, double t) {
  if (V.rows() == 0) return V;
  // Vertical (y) extent and the horizontal centre of the mesh.
  const Eigen::RowVector3d low = V.colwise().minCoeff();
  const Eigen::RowVector3d high = V.colwise().maxCoeff();
  const double height = std::max(high.y() - low.y(), 1e-12);
  const double centre_x = 0.5 * (low.x() + high.x());
  const double centre_z = 0.5 * (low.z() + high.z());

  const double wave = std::sin(2.0 * kPi * t);
  if (wave == 0.0) return V;                 // exactly the identity at t = 0
  const double twist = kMaxTwistRad * wave;  // at the top
  const double bend = kMaxBendRad * wave;    // at the top

  Vertices out(V.rows(), 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const double s = (V(v, 1) - low.y()) / height;  // 0 at the bottom, 1 at the top
    const double dx = V(v, 0) - centre_x;
    const double dz = V(v, 2) - centre_z;

    // Twist the horizontal slice about the vertical axis by twist * s.
    const double twist_angle = twist * s;
    const double ct = std::cos(twist_angle), st = std::sin(twist_angle);
    const double tx = ct * dx + st * dz;
    const double tz = -st * dx + ct * dz;

    // Barr's bend about z: the slice at height s turns by bend * s and sits on
    // the centre line c(s) = integral of (-sin, cos)(bend * u) du, which keeps
    // the centre line's length.
    const double bend_angle = bend * s;
    double cx, cy;
    if (std::abs(bend) < 1e-9) {
      cx = -0.5 * height * bend * s * s;
      cy = height * s;
    } else {
      cx = height * (std::cos(bend_angle) - 1.0) / bend;
      cy = height * std::sin(bend_angle) / bend;
    }
    const double cb = std::cos(bend_angle), sb = std::sin(bend_angle);
    // The slice offset (tx, 0, tz) rotated about z by bend_angle.
    out(v, 0) = centre_x + cx + cb * tx;
    out(v, 1) = low.y() + cy + sb * tx;
    out(v, 2) = centre_z + tz;
  }
  return out;
}

Mesh LoadMakeHumanBody(const std::filesystem::path& base_obj, int levels) {
  if (!std::filesystem::exists(base_obj)) {
    throw InputError(base_obj.string() + ": MakeHuman base mesh not found");
  }
  Mesh body = ReadObjGroup(base_obj, "body");
  if (body.F.rows() == 0) {
    throw InputError(base_obj.string() + ": no faces in group 'body'");
  }
  body.V *= 0.1;  // decimetres to metres
  return LoopSubdivide(body, levels);
}

}  // namespace scanimate::sim
