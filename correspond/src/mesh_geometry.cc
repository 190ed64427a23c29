#include "mesh_geometry.h"

#include <Eigen/Geometry>

namespace scanimate::correspond {

namespace {
Eigen::Vector3d Cross(const Mesh& mesh, int t) {
  const Eigen::Vector3d a = mesh.V.row(mesh.F(t, 0)), b = mesh.V.row(mesh.F(t, 1)),
                        c = mesh.V.row(mesh.F(t, 2));
  return (b - a).cross(c - a);
}
}  // namespace

Eigen::MatrixX3d TriangleCentroids(const Mesh& mesh) {
  Eigen::MatrixX3d c(mesh.F.rows(), 3);
  for (int t = 0; t < mesh.F.rows(); ++t)
    c.row(t) = (mesh.V.row(mesh.F(t, 0)) + mesh.V.row(mesh.F(t, 1)) + mesh.V.row(mesh.F(t, 2))) / 3;
  return c;
}

Eigen::MatrixX3d TriangleNormals(const Mesh& mesh) {
  Eigen::MatrixX3d n(mesh.F.rows(), 3);
  for (int t = 0; t < mesh.F.rows(); ++t) {
    const Eigen::Vector3d cross = Cross(mesh, t);
    const double length = cross.norm();
    n.row(t) =
        length > 0 ? Eigen::RowVector3d(cross.transpose() / length) : Eigen::RowVector3d::Zero();
  }
  return n;
}

Vertices VertexNormals(const Mesh& mesh) {
  Vertices n = Vertices::Zero(mesh.V.rows(), 3);
  for (int t = 0; t < mesh.F.rows(); ++t) {
    const Eigen::RowVector3d cross = Cross(mesh, t).transpose();  // area-weighted
    for (int k = 0; k < 3; ++k) n.row(mesh.F(t, k)) += cross;
  }
  for (int v = 0; v < n.rows(); ++v) {
    const double length = n.row(v).norm();
    if (length > 0) n.row(v) /= length;
  }
  return n;
}

Eigen::VectorXd DoubleAreas(const Mesh& mesh) {
  Eigen::VectorXd a(mesh.F.rows());
  for (int t = 0; t < mesh.F.rows(); ++t) a[t] = Cross(mesh, t).norm();
  return a;
}

}  // namespace scanimate::correspond
