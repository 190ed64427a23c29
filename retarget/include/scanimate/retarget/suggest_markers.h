#pragma once
// Suggested marker correspondences, for generated and well-aligned meshes
// (`scanimate scan --template`, `scanimate example`, tests and benchmarks);
// a studio marks real scans by hand or with a tool (docs/correspondences.md).
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::retarget {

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

// What SuggestLabelledCorrespondences reads; the sources name the files in
// messages.
struct LabelledMesh {
  const Mesh* mesh = nullptr;
  const std::vector<int>* labels = nullptr;  // one per triangle of *mesh
  std::string source;                        // e.g. "template_reference.obj"
  std::string labels_source;                 // e.g. "template_labels.json"
};

// The suggestion `scanimate scan --template` writes: each of
// template_triangles (the caller's marker candidates, e.g.
// tracking::TemplateMarkerTriangles) paired with the nearest target triangle
// of the same label, each pair named "label L" after its label, and the
// result checked by ValidateCorrespondences. Throws InputError naming the
// labels file when a label count differs from its mesh's triangles or a
// marker triangle is out of range, and ValidateCorrespondences' error when
// the pairs do not cover the target (`output` names the file in messages).
Correspondences SuggestLabelledCorrespondences(const LabelledMesh& template_reference,
                                               const LabelledMesh& target,
                                               const std::vector<int>& template_triangles,
                                               const std::string& output);

// What a scan's connected component is taken for (`scanimate scan
// --performer FILE`): the largest is the body; another is not body, and is
// kept at rest (Correspondences::fixed_components), when it lies below the
// body's feet, apart from the body, or is a small fragment (see
// docs/correspondences.md); otherwise it is a body part and gets markers.
struct ScanComponent {
  int component = 0;  // as ValidateCorrespondences numbers them (CheckMesh)
  int triangles = 0;
  int example_triangle = 0;     // its first triangle
  double size = 0;              // bounding-box diagonal, metres
  double height = 0;            // bounding-box extent along y, metres
  double distance_to_body = 0;  // nearest vertex to the body's, metres (0 for the body)
  bool body = false;            // the body or a part of it: needs markers
  std::string what;             // e.g. "the body", "below the feet"
};

// The components of `scan` (y up), the largest first. Components without
// triangles (unreferenced vertices) are left out.
std::vector<ScanComponent> ClassifyScanComponents(const Mesh& scan);

// SuggestLabelledCorrespondences for a scan that may hold more than a body:
// the components ClassifyScanComponents finds not body, and body parts on
// which no suggested marker landed, are listed in fixed_components (named
// after what they are), the rest get markers as SuggestLabelledCorrespondences
// gives them; `notes` gets one line per component saying what was done with
// it ("component 1 (12 triangles, 1 mm across, 9 mm from the body): a loose
// fragment: fixed (kept at rest)"). Throws what SuggestLabelledCorrespondences
// throws.
Correspondences SuggestScanCorrespondences(const LabelledMesh& template_reference,
                                           const LabelledMesh& target,
                                           const std::vector<int>& template_triangles,
                                           const std::string& output,
                                           std::vector<std::string>* notes);

// Completes suggested pairs for a scan that may hold more than a body: the
// components ClassifyScanComponents finds not body, and body parts on which
// no pair landed, are appended to fixed_components (named after what they
// are); `notes` (may be null) gets the line per component described above.
// The pairs' target triangles must be in range.
void FixUnmarkedComponents(const Mesh& scan, Correspondences* correspondences,
                           std::vector<std::string>* notes);

}  // namespace scanimate::retarget
