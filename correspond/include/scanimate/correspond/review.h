#pragma once
// What the correspondence page warns about while markers are placed (and
// `scanimate correspond check`): the file's own errors, and the signs of a
// marking that will retarget badly though it is valid.
#include <optional>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::correspond {

enum class WarningKind {
  kComponentWithoutMarker,  // a scan component with neither a marker nor "fixed"
  kDegenerateTriangle,      // a marker triangle without area, on either mesh
  kSideMismatch,            // a left segment's marker on the scan's right (or back)
  kFewMarkers,              // a segment with fewer than kFewMarkers markers
  kInvalid,                 // the pair cannot be used (index out of range, duplicate)
};
// "component_without_marker", "degenerate_triangle", ... (the page's names).
const char* WarningKindName(WarningKind kind);

struct Warning {
  WarningKind kind;
  std::string message;
  std::optional<int> pair;      // index into pairs
  std::optional<int> segment;   // template bone
  std::optional<int> triangle;  // a scan triangle (of the component at fault)
};

struct Review {
  // ValidateCorrespondences' message when the set cannot retarget as it is
  // (empty when it can).
  std::vector<std::string> errors;
  std::vector<Warning> warnings;
  bool ok() const { return errors.empty(); }
};

// Segments with fewer markers than this are warned about.
inline constexpr int kFewMarkers = 3;

Review ReviewCorrespondences(const retarget::Correspondences& correspondences,
                             const ArticulatedTemplate& body, const Mesh& scan,
                             const std::string& source);

}  // namespace scanimate::correspond
