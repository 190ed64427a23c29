#include "scanimate/sim/markers.h"

#include <cmath>

namespace scanimate::sim {

std::vector<int> ChainMarkerTriangles(const ChainTemplate& chain, int per_segment) {
  std::vector<int> markers;
  for (int s = 0; s < chain.num_segments; ++s) {
    std::vector<int> side;
    for (int t = 0; t < chain.mesh.F.rows(); ++t) {
      if (chain.triangle_segment[t] != s) continue;
      const Eigen::Vector3d a = chain.mesh.V.row(chain.mesh.F(t, 0));
      const Eigen::Vector3d b = chain.mesh.V.row(chain.mesh.F(t, 1));
      const Eigen::Vector3d c = chain.mesh.V.row(chain.mesh.F(t, 2));
      // The chain runs along x: side triangles have normals with no x part.
      if (std::abs((b - a).cross(c - a).normalized().x()) < 0.1) side.push_back(t);
    }
    if (side.empty()) continue;
    for (int k = 0; k < per_segment; ++k) {
      const size_t index = (k * side.size()) / per_segment + side.size() / (2 * per_segment);
      markers.push_back(side[std::min(index, side.size() - 1)]);
    }
  }
  return markers;
}

}  // namespace scanimate::sim
