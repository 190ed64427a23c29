#pragma once
// Marker placement on generated templates.
#include <vector>

#include "scanimate/sim/shapes.h"

namespace scanimate::sim {

// `per_segment` side triangles of each chain segment (normals perpendicular
// to the chain, caps left out), spread evenly along and around it.
std::vector<int> ChainMarkerTriangles(const ChainTemplate& chain, int per_segment);

}  // namespace scanimate::sim
