#pragma once
// Internal to sim: skinning-weight helpers shared by the generated and the
// MakeHuman people.
#include <array>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/sim/people.h"

namespace scanimate::sim::internal {

// Keeps the four largest of each vertex's dense weights and normalises them
// to sum to 1 (sorted in decreasing order). Throws std::logic_error for a
// vertex whose weights are all zero.
SkinWeights CompactWeights(const std::vector<std::array<double, tracking::kNumBones>>& dense);

// `iterations` Jacobi steps w <- (w + mean of the edge neighbours' w) / 2.
void SmoothDenseWeights(const Triangles& F, int iterations,
                        std::vector<std::array<double, tracking::kNumBones>>* dense);

}  // namespace scanimate::sim::internal
