#include "scanimate/core/mesh.h"

namespace scanimate {

double BoundingBoxDiagonal(const Vertices& V) {
  if (V.rows() == 0) return 0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

}  // namespace scanimate
