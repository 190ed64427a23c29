#pragma once
// Marker correspondences between template and target triangles; the file
// format is documented in docs/correspondences.md.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::retarget {

struct CorrespondencePair {
  // Markers a file may hold: far more than any scan is marked with (a studio
  // uses about a hundred), few enough to be read in a moment.
  static constexpr std::size_t kMaxPairs = 100000;
  int template_triangle = -1;  // 0-based index into the template's F
  int target_triangle = -1;    // 0-based index into the target's F
  std::string name;            // optional, e.g. "left_knee"
};

struct Correspondences {
  std::vector<CorrespondencePair> pairs;
  std::string source;  // where they were read from (for messages); may be empty
};

// Parses the JSON file; throws InputError naming the file and the pair (its
// index and name) or key at fault for malformed JSON, a wrong version,
// missing or non-integer indices, and more than kMaxPairs pairs (a file too
// large to hold that many is refused before it is parsed).
Correspondences ReadCorrespondences(const std::filesystem::path& path);
void WriteCorrespondences(const std::filesystem::path& path, const Correspondences& c);

// Checks the pairs against the meshes: indices in range, no duplicate
// template or target triangle, a marker on every connected component of the
// target, no marked target triangle that is degenerate. Throws InputError
// listing the first ten problems found, how many more there are and, when
// they are many of one kind, the likely cause (`source` names the file). A
// mesh without triangles is reported as such, not as a problem per pair.
void ValidateCorrespondences(const Correspondences& c, const Mesh& template_reference,
                             const Mesh& target, const std::string& source);

// Suggested correspondences (for generated meshes): suggest_markers.h.

}  // namespace scanimate::retarget
