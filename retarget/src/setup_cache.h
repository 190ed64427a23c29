#pragma once
// The fast method's set-up kept on disk (RetargetOptions::setup_cache,
// docs/retarget.md "Set-up cache"): what set-up computes that costs time
// (the per-frame strategy and thread count chosen by timing, the harmonic
// basis and the single-precision Poisson factor when the strategy uses
// them), so that a restarted retarget daemon reads it in a fraction of a
// second instead of factorising and timing again. The file is a core checked file
// (core/checked_file.h): it reads back whole and unchanged or not at all.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cholmod_solver.h"
#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/retarget/retargeter.h"

namespace scanimate::retarget::internal {

// Raised inside set-up when a cache's contents do not fit the inputs after
// all (a stale file that hashes alike): set-up then starts again without it.
struct StaleSetupCache {
  std::string why;
};

struct SetupCache {
  // Of everything the set-up depends on (SetupCacheKey): a file for other
  // inputs is not used.
  std::uint64_t key = 0;
  // The strategy timed at set-up; the basis and the float factor are kept
  // when it uses them (empty otherwise).
  bool use_basis = false;
  bool use_float_poisson = false;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> harmonic_basis;
  // The FloatSupernodalFactor's inputs.
  int factor_size = 0;
  std::vector<int> permutation;
  std::vector<FloatSupernodalFactor::Supernode> supernodes;
  std::vector<int> rows;
  std::vector<float> values;
  int frame_threads = 1;
  // The summary's figures of the set-up that wrote the file.
  std::string ordering, orderings_tried, frame_strategy, frame_strategy_reason;
  double factor_nonzeros = 0;
  double float_solve_error = 0;
};

// A 64-bit hash of the meshes, the correspondences, the options (but
// setup_cache), the cores and the cache's version.
std::uint64_t SetupCacheKey(const Mesh& target, const Mesh& template_reference,
                            const Correspondences& correspondences, const RetargetOptions& options,
                            int cores);

// The file's bytes (for WriteCheckedFile).
std::string EncodeSetupCache(const SetupCache& cache);
// The cache in `file`, or nullopt with *why ("missing", damaged, another
// version, not a cache).
std::optional<SetupCache> ReadSetupCacheFile(const std::filesystem::path& file, std::string* why);

}  // namespace scanimate::retarget::internal
