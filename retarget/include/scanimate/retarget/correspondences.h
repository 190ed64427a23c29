#pragma once
// Marker correspondences between template and target triangles; the file
// format is documented in docs/correspondences.md.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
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

// A connected component of the target kept at rest in every frame instead
// of being moved by markers (a pedestal, a base, a loose fragment): named by
// any one of its triangles (version 2 of the file).
struct FixedComponent {
  // Entries a file may hold (each names a different component).
  static constexpr std::size_t kMaxFixedComponents = 100000;
  int target_triangle = -1;  // 0-based index into the target's F
  std::string name;          // optional, e.g. "pedestal"
};

struct Correspondences {
  std::vector<CorrespondencePair> pairs;
  std::vector<FixedComponent> fixed_components;
  std::string source;  // where they were read from (for messages); may be empty
};

// Parses the JSON file (version 1, or 2 with "fixed_components"); throws
// InputError naming the file and the pair or fixed component (its index and
// name) or key at fault for malformed JSON, a wrong version, missing or
// non-integer indices, "fixed_components" in a version 1 file, and more than
// kMaxPairs pairs or kMaxFixedComponents fixed components (a file too large
// to hold that many is refused before it is parsed).
Correspondences ReadCorrespondences(const std::filesystem::path& path);
// The same from the file's text (e.g. a request body); `source` names it in
// messages.
Correspondences ParseCorrespondences(std::string_view text, const std::string& source);
// Writes version 1 when there are no fixed components (what older builds
// read), version 2 otherwise.
void WriteCorrespondences(const std::filesystem::path& path, const Correspondences& c);
// The text WriteCorrespondences writes.
std::string CorrespondencesJson(const Correspondences& c);

// Checks the pairs and fixed components against the meshes: indices in
// range, no duplicate template or target triangle, a marker or a fixed entry
// on every connected component of the target (not both, and no component
// fixed twice), no marked target triangle that is degenerate. Throws InputError
// listing the first ten problems found, how many more there are and, when
// they are many of one kind, the likely cause (`source` names the file). A
// mesh without triangles is reported as such, not as a problem per pair.
void ValidateCorrespondences(const Correspondences& c, const Mesh& template_reference,
                             const Mesh& target, const std::string& source);

// Suggested correspondences (for generated meshes): suggest_markers.h.

}  // namespace scanimate::retarget
