#include "silhouette_energy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include <ceres/jet.h>
#include <Eigen/Geometry>

namespace scanimate::tracking::internal {
namespace {

template <int N>
using PointJacobian = Eigen::Matrix<double, 3, N>;

// Pixel of a world point and its 2x3 derivative (Camera::Project's maths,
// differentiated by hand); false when not in front.
bool ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& x, Eigen::Vector2d* uv,
                         Eigen::Matrix<double, 2, 3>* jacobian) {
  const Eigen::Vector3d p = camera.rotation_cam_from_world * x + camera.translation_cam_from_world;
  if (!(p.z() > 1e-6)) return false;
  const double iz = 1.0 / p.z();
  const double a = p.x() * iz, b = p.y() * iz;
  const auto& k = camera.intrinsics.distortion;
  const double r2 = a * a + b * b;
  const double radial = 1.0 + ((k[4] * r2 + k[1]) * r2 + k[0]) * r2;
  const double dradial = k[0] + (2.0 * k[1] + 3.0 * k[4] * r2) * r2;  // d radial / d r2
  const double xd = a * radial + 2.0 * k[2] * a * b + k[3] * (r2 + 2.0 * a * a);
  const double yd = b * radial + k[2] * (r2 + 2.0 * b * b) + 2.0 * k[3] * a * b;
  const double fx = camera.intrinsics.fx, fy = camera.intrinsics.fy;
  *uv = Eigen::Vector2d(fx * xd + camera.intrinsics.cx, fy * yd + camera.intrinsics.cy);
  Eigen::Matrix2d d_distorted;  // d(xd, yd) / d(a, b)
  d_distorted(0, 0) = radial + 2.0 * a * a * dradial + 2.0 * k[2] * b + 6.0 * k[3] * a;
  d_distorted(0, 1) = 2.0 * a * b * dradial + 2.0 * k[2] * a + 2.0 * k[3] * b;
  d_distorted(1, 0) = 2.0 * a * b * dradial + 2.0 * k[2] * a + 2.0 * k[3] * b;
  d_distorted(1, 1) = radial + 2.0 * b * b * dradial + 6.0 * k[2] * b + 2.0 * k[3] * a;
  Eigen::Matrix<double, 2, 3> d_normalised;  // d(a, b) / d p
  d_normalised << iz, 0.0, -a * iz, 0.0, iz, -b * iz;
  const Eigen::Matrix2d focal = Eigen::Vector2d(fx, fy).asDiagonal();
  *jacobian = focal * d_distorted * d_normalised * camera.rotation_cam_from_world;
  return true;
}

// Fills the residuals (and, when jacobian is not null, the row-major
// residuals x N Jacobian) from the active points' positions x and their
// Jacobians J: inside points first (slots 0..num_inside-1, each seen by every
// view), then one slot per contour match.
template <int N>
void FillResiduals(const std::vector<const ViewFrame*>& views, int num_inside,
                   const std::vector<ContourMatch>& matches, const EnergyWeights& weights,
                   int threads, const std::vector<Eigen::Vector3d>& x,
                   const std::vector<PointJacobian<N>>* J, double* residuals, double* jacobian) {
  const int num_views = static_cast<int>(views.size());
  std::vector<int> matches_per_view(num_views, 0);
  for (const ContourMatch& m : matches) ++matches_per_view[m.view];
  const double inside_scale = std::sqrt(weights.inside / std::max(1, num_inside));
  auto zero_row = [&](int r) {
    residuals[r] = 0.0;
    if (jacobian) std::fill(jacobian + r * N, jacobian + (r + 1) * N, 0.0);
  };
  // Rows of view v's inside points: v * num_inside + k; the views are
  // independent, so they are filled in parallel.
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (int v = 0; v < num_views; ++v) {
    const ViewFrame& view = *views[v];
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> dproj;
    for (int k = 0; k < num_inside; ++k) {
      const int row = v * num_inside + k;
      if (!view.camera().Project(x[k], &uv) || !view.InImage(uv.x(), uv.y())) {
        zero_row(row);
        continue;
      }
      double d = 0.0, du = 0.0, dv = 0.0;
      view.OutsideDistance(uv.x(), uv.y(), &d, &du, &dv);
      residuals[row] = inside_scale * d;
      if (!jacobian) continue;
      // Most points lie inside, where the distance is flat zero: no
      // projection Jacobian needed (the row is exactly zero).
      if (du == 0.0 && dv == 0.0) {
        std::fill(jacobian + row * N, jacobian + (row + 1) * N, 0.0);
        continue;
      }
      ProjectWithJacobian(view.camera(), x[k], &uv, &dproj);
      const Eigen::Matrix<double, 1, 3> g = inside_scale * (du * dproj.row(0) + dv * dproj.row(1));
      Eigen::Map<Eigen::Matrix<double, 1, N>>(jacobian + row * N) = g * (*J)[k];
    }
  }
  const int first_contour_row = num_views * num_inside;
  const int num_matches = static_cast<int>(matches.size());
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (int m = 0; m < num_matches; ++m) {
    const int row = first_contour_row + 2 * m;
    const ContourMatch& match = matches[m];
    const int slot = num_inside + m;
    const double scale =
        match.weight * std::sqrt(weights.contour / std::max(1, matches_per_view[match.view]));
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> dproj;
    if (!ProjectWithJacobian(views[match.view]->camera(), x[slot], &uv, &dproj)) {
      zero_row(row);
      zero_row(row + 1);
      continue;
    }
    residuals[row] = scale * (uv.x() - match.target.x());
    residuals[row + 1] = scale * (uv.y() - match.target.y());
    if (jacobian) {
      Eigen::Map<Eigen::Matrix<double, 2, N, Eigen::RowMajor>>(jacobian + row * N) =
          scale * dproj * (*J)[slot];
    }
  }
}

std::vector<int> ActiveVertices(const std::vector<int>& inside,
                                const std::vector<ContourMatch>& matches) {
  std::vector<int> active = inside;
  for (const ContourMatch& m : matches) active.push_back(m.vertex);
  return active;
}

}  // namespace

std::vector<int> SubsampleVertices(const TemplateBody& body, int per_segment) {
  std::vector<int> first(kNumBones + 1, body.num_vertices());
  for (int v = body.num_vertices() - 1; v >= 0; --v) first[body.vertex_bone()[v]] = v;
  std::vector<int> picked;
  for (int bone = 0; bone < kNumBones; ++bone) {
    const int begin = first[bone];
    int end = body.num_vertices();
    for (int b = bone + 1; b < kNumBones; ++b) end = std::min(end, first[b]);
    const int count = end - begin;
    // A golden-ratio stride through the segment's ring-by-ring vertex list
    // spreads the picks both along and around it (an even stride that is a
    // multiple of the ring size would pick a few lines along the segment).
    const int wanted = std::min(count, per_segment);
    std::vector<char> taken(count, 0);
    const int stride = std::max(1, static_cast<int>(0.6180339887 * count));
    int at = 0;
    for (int k = 0; k < wanted; ++k) {
      while (taken[at]) at = (at + 1) % count;
      taken[at] = 1;
      picked.push_back(begin + at);
      at = (at + stride) % count;
    }
  }
  return picked;
}

Vertices BoneFrameNormals(const TemplateBody& body) {
  const Mesh& mesh = body.zero_pose_mesh();
  Vertices normals = Vertices::Zero(mesh.V.rows(), 3);
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0));
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1));
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    for (int i = 0; i < 3; ++i) normals.row(mesh.F(f, i)) += n.transpose();
  }
  for (int v = 0; v < normals.rows(); ++v) normals.row(v).normalize();
  return normals;
}

int NumSilhouetteResiduals(int views, int inside_points, int matches) {
  return views * inside_points + 2 * matches;
}

SilhouetteCostBase::SilhouetteCostBase(const TemplateBody& body, SilhouetteTerms terms,
                                       const std::vector<int>& parameter_block_sizes)
    : body_(body),
      terms_(std::move(terms)),
      active_(ActiveVertices(terms_.inside_vertices, terms_.matches)) {
  set_num_residuals(NumSilhouetteResiduals(static_cast<int>(terms_.views.size()),
                                           static_cast<int>(terms_.inside_vertices.size()),
                                           static_cast<int>(terms_.matches.size())));
  for (int size : parameter_block_sizes) mutable_parameter_block_sizes()->push_back(size);
}

bool PoseSilhouetteCost::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const double* pose = parameters[0];
  const int num_inside = static_cast<int>(terms_.inside_vertices.size());
  std::vector<Eigen::Vector3d> x(active_.size());
  if (jacobians == nullptr || jacobians[0] == nullptr) {
    // The line search's candidate comes again at the very same parameters:
    // equal values (the cache holds a copy of an evaluated pose, never NaN).
    if (!cached_residuals_.empty() && std::equal(pose, pose + kNumDofs, cached_pose_.data())) {
      std::copy(cached_residuals_.begin(), cached_residuals_.end(), residuals);
      return true;
    }
    std::array<RigidTransform<double>, kNumBones> world_from_bone;
    ComputeWorldFromBone<double>(body_.skeleton().offsets(), pose, &world_from_bone);
    for (std::size_t i = 0; i < active_.size(); ++i)
      x[i] = body_.PoseVertex<double>(active_[i], world_from_bone);
    FillResiduals<kNumDofs>(terms_.views, num_inside, terms_.matches, terms_.weights,
                            terms_.threads, x, nullptr, residuals, nullptr);
    std::copy(pose, pose + kNumDofs, cached_pose_.data());
    cached_residuals_.assign(residuals, residuals + num_residuals());
    return true;
  }
  // A rotation degree of freedom turns every point x of its bone and the
  // bones below about its world axis w through the joint c: dx = w x (x - c);
  // a root translation moves them along its axis.
  std::array<RigidTransform<double>, kNumBones> world_from_bone;
  std::array<Eigen::Vector3d, kNumDofs> axis, centre;
  const auto& dofs = Dofs();
  const auto& offsets = body_.skeleton().offsets();
  for (int bone = 0; bone < kNumBones; ++bone) {
    const int parent = kBoneParent[bone];
    const Eigen::Matrix3d parent_rotation =
        parent < 0 ? Eigen::Matrix3d::Identity() : world_from_bone[parent].rotation;
    Eigen::Vector3d joint = parent < 0 ? offsets[bone] : world_from_bone[parent] * offsets[bone];
    const int first = FirstDof(bone);
    for (int d = first; d < first + NumDofs(bone); ++d) {
      if (dofs[d].kind == DofKind::kTranslation) joint += dofs[d].axis * pose[d];
    }
    Eigen::Matrix3d rotation = parent_rotation;
    for (int d = first; d < first + NumDofs(bone); ++d) {
      if (dofs[d].kind != DofKind::kRotation) {
        axis[d] = dofs[d].axis;  // the root's parent frame is the world
        continue;
      }
      axis[d] = rotation * dofs[d].axis;
      centre[d] = joint;
      rotation = rotation * AxisAngleRotation(dofs[d].axis, pose[d]);
    }
    world_from_bone[bone].rotation = rotation;
    world_from_bone[bone].translation = joint;
  }
  std::array<int, kNumBones> first_dof, end_dof;
  for (int b = 0; b < kNumBones; ++b) {
    first_dof[b] = FirstDof(b);
    end_dof[b] = first_dof[b] + NumDofs(b);
  }
  std::vector<PointJacobian<kNumDofs>> J(active_.size());
  for (std::size_t i = 0; i < active_.size(); ++i) {
    const int bone = body_.vertex_bone()[active_[i]];
    x[i] = body_.PoseVertex<double>(active_[i], world_from_bone);
    J[i].setZero();
    for (int b = bone; b >= 0; b = kBoneParent[b]) {
      for (int d = first_dof[b]; d < end_dof[b]; ++d) {
        J[i].col(d) =
            dofs[d].kind == DofKind::kTranslation ? axis[d] : axis[d].cross(x[i] - centre[d]);
      }
    }
  }
  FillResiduals<kNumDofs>(terms_.views, num_inside, terms_.matches, terms_.weights, terms_.threads,
                          x, &J, residuals, jacobians[0]);
  return true;
}

int ShapeBoneOf(int bone) {
  static constexpr std::array<int, kNumBones> kShapeBone = {0, 1, 2, 3, 4, 5, 6, 4,
                                                            5, 6, 7, 8, 9, 7, 8, 9};
  return kShapeBone.at(bone);
}

void ExpandShapeScales(const double* shape, double* length_scale, double* girth_scale) {
  for (int b = 0; b < kNumBones; ++b) {
    length_scale[b] = shape[ShapeBoneOf(b)];
    girth_scale[b] = shape[kNumShapeBones + ShapeBoneOf(b)];
  }
}

bool ShapeSilhouetteCost::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  constexpr int N = kNumDofs + kNumShapeParameters;
  using Jet = ceres::Jet<double, N>;
  const double* pose = parameters[0];
  const double* shape = parameters[1];
  std::array<Jet, kNumDofs> pose_jets;
  for (int d = 0; d < kNumDofs; ++d) pose_jets[d] = Jet(pose[d], d);
  std::array<Jet, kNumShapeParameters> shape_jets;
  for (int s = 0; s < kNumShapeParameters; ++s) shape_jets[s] = Jet(shape[s], kNumDofs + s);
  std::array<Jet, kNumBones> length, girth;
  for (int b = 0; b < kNumBones; ++b) {
    length[b] = shape_jets[ShapeBoneOf(b)];
    girth[b] = shape_jets[kNumShapeBones + ShapeBoneOf(b)];
  }
  std::array<RigidTransform<Jet>, kNumBones> world_from_bone;
  ComputeWorldFromBone<Jet>(body_.ScaledBoneOffsets<Jet>(length.data(), girth.data()),
                            pose_jets.data(), &world_from_bone);
  const int num_inside = static_cast<int>(terms_.inside_vertices.size());
  std::vector<Eigen::Vector3d> x(active_.size());
  std::vector<PointJacobian<N>> J(active_.size());
  for (std::size_t i = 0; i < active_.size(); ++i) {
    const int v = active_[i];
    const int bone = body_.vertex_bone()[v];
    const Eigen::Matrix<Jet, 3, 1> p =
        world_from_bone[bone] * body_.ScaledBoneFrameVertex<Jet>(v, length[bone], girth[bone]);
    for (int k = 0; k < 3; ++k) {
      x[i][k] = p[k].a;
      J[i].row(k) = p[k].v.transpose();
    }
  }
  const bool want = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
  if (!want) {
    FillResiduals<N>(terms_.views, num_inside, terms_.matches, terms_.weights, terms_.threads, x,
                     nullptr, residuals, nullptr);
    return true;
  }
  std::vector<double> full(static_cast<std::size_t>(num_residuals()) * N);
  FillResiduals<N>(terms_.views, num_inside, terms_.matches, terms_.weights, terms_.threads, x, &J,
                   residuals, full.data());
  for (int r = 0; r < num_residuals(); ++r) {
    const double* row = full.data() + static_cast<std::size_t>(r) * N;
    if (jacobians[0]) std::copy(row, row + kNumDofs, jacobians[0] + r * kNumDofs);
    if (jacobians[1]) std::copy(row + kNumDofs, row + N, jacobians[1] + r * kNumShapeParameters);
  }
  return true;
}

namespace {

// Fills the pixels (centres at integer coordinates) of a triangle.
void FillTriangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                  cv::Mat* mask) {
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
  const int x1 =
      std::min(mask->cols - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
  const int y1 =
      std::min(mask->rows - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
  if (x0 > x1 || y0 > y1) return;
  const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (area == 0.0) return;
  const double sign = area > 0 ? 1.0 : -1.0;
  auto edge = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, double x, double y) {
    return (q.x() - p.x()) * (y - p.y()) - (q.y() - p.y()) * (x - p.x());
  };
  for (int y = y0; y <= y1; ++y) {
    unsigned char* row = mask->ptr<unsigned char>(y);
    for (int x = x0; x <= x1; ++x) {
      if (sign * edge(a, b, x, y) >= 0 && sign * edge(b, c, x, y) >= 0 &&
          sign * edge(c, a, x, y) >= 0)
        row[x] = 1;
    }
  }
}

}  // namespace

ModelViews RenderModel(const Mesh& posed, const std::vector<const ViewFrame*>& views, int threads) {
  ModelViews model;
  model.low_masks.resize(views.size());
  model.pixels.resize(views.size());
  model.in_front.resize(views.size());
  const int num_vertices = static_cast<int>(posed.V.rows());
  const int num_views = static_cast<int>(views.size());
#pragma omp parallel for num_threads(threads) schedule(dynamic) if (threads > 1)
  for (int i = 0; i < num_views; ++i) {
    const ViewFrame& view = *views[i];
    if (!view.used()) continue;
    const double o = view.overlap_scale();
    cv::Mat mask = cv::Mat::zeros(view.low_mask().size(), CV_8UC1);
    const Eigen::Vector3d centre = view.camera().CentreInWorld();
    std::vector<Eigen::Vector2d>& pixels = model.pixels[i];
    std::vector<char>& valid = model.in_front[i];
    std::vector<Eigen::Vector2d> low(num_vertices);
    pixels.assign(num_vertices, Eigen::Vector2d::Zero());
    valid.assign(num_vertices, 0);
    for (int v = 0; v < num_vertices; ++v) {
      valid[v] = view.camera().Project(posed.V.row(v).transpose(), &pixels[v]);
      low[v] = (pixels[v].array() + 0.5) / o - 0.5;
    }
    for (int f = 0; f < posed.F.rows(); ++f) {
      const int a = posed.F(f, 0), b = posed.F(f, 1), c = posed.F(f, 2);
      if (!valid[a] || !valid[b] || !valid[c]) continue;
      // Back faces are covered by front faces of the closed segments.
      const Eigen::Vector3d pa = posed.V.row(a), pb = posed.V.row(b), pc = posed.V.row(c);
      if ((pb - pa).cross(pc - pa).dot(pa - centre) >= 0) continue;
      FillTriangle(low[a], low[b], low[c], &mask);
    }
    model.low_masks[i] = mask;
  }
  return model;
}

double MaskOverlap(const cv::Mat& model, const cv::Mat& silhouette) {
  int both = 0, either = 0;
  for (int y = 0; y < model.rows; ++y) {
    const unsigned char* m = model.ptr<unsigned char>(y);
    const unsigned char* s = silhouette.ptr<unsigned char>(y);
    for (int x = 0; x < model.cols; ++x) {
      both += m[x] & s[x];
      either += m[x] | s[x];
    }
  }
  return either == 0 ? 0.0 : static_cast<double>(both) / either;
}

std::vector<ContourMatch> MatchContours(const Vertices& posed, const Vertices& normals,
                                        const ModelViews& model,
                                        const std::vector<const ViewFrame*>& views,
                                        double robust_px, int threads) {
  struct Candidate {
    Eigen::Vector2d uv;
    Eigen::Vector2d normal;  // the projected outward normal
    int vertex;
  };
  const int num_views = static_cast<int>(views.size());
  std::vector<std::vector<ContourMatch>> per_view(num_views);
#pragma omp parallel for num_threads(threads) schedule(dynamic) if (threads > 1)
  for (int i = 0; i < num_views; ++i) {
    const ViewFrame& view = *views[i];
    if (!view.used() || view.contour().empty()) continue;
    std::vector<ContourMatch>& matches = per_view[i];
    std::vector<Candidate> candidates;
    const cv::Mat& mask = model.low_masks[i];
    const double o = view.overlap_scale();
    const Eigen::Vector3d centre = view.camera().CentreInWorld();
    for (int v = 0; v < posed.rows(); ++v) {
      const Eigen::Vector3d p = posed.row(v).transpose();
      const Eigen::Vector3d n = normals.row(v).transpose();
      if (!model.in_front[i][v]) continue;
      const Eigen::Vector3d ray = (p - centre).normalized();
      if (std::abs(n.dot(ray)) > 0.5) continue;
      const Eigen::Vector2d& uv = model.pixels[i][v];
      const int x = static_cast<int>(std::lround((uv.x() + 0.5) / o - 0.5));
      const int y = static_cast<int>(std::lround((uv.y() + 0.5) / o - 0.5));
      // On the model's outline: background within one low-resolution pixel.
      bool outline = false;
      for (int dy = -1; dy <= 1 && !outline; ++dy) {
        for (int dx = -1; dx <= 1 && !outline; ++dx) {
          const int xx = x + dx, yy = y + dy;
          outline = xx < 0 || yy < 0 || xx >= mask.cols || yy >= mask.rows ||
                    mask.at<unsigned char>(yy, xx) == 0;
        }
      }
      if (!outline) continue;
      Eigen::Vector2d tip;
      if (!view.camera().Project(p + 0.01 * n, &tip)) continue;
      const Eigen::Vector2d normal = tip - uv;
      if (normal.norm() < 1e-9) continue;
      candidates.push_back({uv, normal.normalized(), v});
    }
    if (candidates.empty()) continue;
    // The nearest candidate of each sample by a sweep outwards from the
    // sample's row through the candidates sorted by row, stopped where the
    // row distance alone exceeds the best so far; ties go to the first
    // candidate in vertex order, as a plain scan of them all would.
    const int num_candidates = static_cast<int>(candidates.size());
    std::vector<int> by_row(num_candidates);
    std::iota(by_row.begin(), by_row.end(), 0);
    std::stable_sort(by_row.begin(), by_row.end(),
                     [&](int a, int b) { return candidates[a].uv.y() < candidates[b].uv.y(); });
    std::vector<double> rows(num_candidates);
    for (int k = 0; k < num_candidates; ++k) rows[k] = candidates[by_row[k]].uv.y();
    for (std::size_t s = 0; s < view.contour().size(); ++s) {
      const Eigen::Vector2d& sample = view.contour()[s];
      const Eigen::Vector2d& sample_normal = view.contour_normals()[s];
      double best = std::numeric_limits<double>::infinity();
      int best_candidate = -1;
      // False once this candidate and all further ones are too far.
      auto visit = [&](int k) {
        const double dy = rows[k] - sample.y();
        if (dy * dy > best) return false;
        const int index = by_row[k];
        const Candidate& c = candidates[index];
        // Only outlines facing the same way: the front edge of one leg is
        // not the back edge of the other.
        if (c.normal.dot(sample_normal) < 0.3) return true;
        const double d = (c.uv - sample).squaredNorm();
        if (d < best || (d == best && index < best_candidate)) {
          best = d;
          best_candidate = index;
        }
        return true;
      };
      const int start =
          static_cast<int>(std::lower_bound(rows.begin(), rows.end(), sample.y()) - rows.begin());
      for (int k = start; k < num_candidates && visit(k); ++k) {
      }
      for (int k = start - 1; k >= 0 && visit(k); --k) {
      }
      if (best_candidate < 0) continue;
      const double distance = std::sqrt(best);
      matches.push_back({i, candidates[best_candidate].vertex, sample,
                         1.0 / std::sqrt(1.0 + (distance / robust_px) * (distance / robust_px))});
    }
  }
  std::vector<ContourMatch> matches;
  for (const auto& view_matches : per_view)
    matches.insert(matches.end(), view_matches.begin(), view_matches.end());
  return matches;
}

}  // namespace scanimate::tracking::internal
