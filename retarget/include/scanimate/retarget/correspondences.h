#pragma once
// Marker correspondences between template and target triangles; the file
// format is documented in docs/correspondences.md.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::retarget {

struct CorrespondencePair {
  int template_triangle = -1;  // 0-based index into the template's F
  int target_triangle = -1;    // 0-based index into the target's F
  std::string name;            // optional, e.g. "left_knee"
};

struct Correspondences {
  std::vector<CorrespondencePair> pairs;
  std::string source;  // where they were read from (for messages); may be empty
};

// Parses the JSON file; throws InputError naming the file and the pair (or
// key) at fault for malformed JSON, a wrong version, missing or non-integer
// indices.
Correspondences ReadCorrespondences(const std::filesystem::path& path);
void WriteCorrespondences(const std::filesystem::path& path, const Correspondences& c);

// Checks the pairs against the meshes: indices in range, no duplicate
// template or target triangle, a marker on every connected component of the
// target, no marked target triangle that is degenerate. Throws InputError
// listing every problem found (`source` names the file in the message).
void ValidateCorrespondences(const Correspondences& c, const Mesh& template_reference,
                             const Mesh& target, const std::string& source);

// Suggests correspondences: each given template triangle paired with the
// target triangle whose centroid is nearest to its own once the template's
// bounding box is mapped onto the target's (per axis). For generated and
// well-aligned meshes; a studio marks real scans by hand or with a tool.
Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles);
// The same, each template triangle paired only with a target triangle of the
// same label (e.g. the bone it belongs to), so a thin limb never maps onto
// the torso beside it. template_labels: #F of the template; target_labels:
// #F of the target. A template triangle whose label no target triangle has
// gets no pair.
Correspondences NearestTriangleCorrespondences(const Mesh& template_reference, const Mesh& target,
                                               const std::vector<int>& template_triangles,
                                               const std::vector<int>& template_labels,
                                               const std::vector<int>& target_labels);

}  // namespace scanimate::retarget
