#pragma once
// Suggested correspondences for any scan (`scanimate correspond suggest`,
// the page's Suggest button; docs/correspond.md): the template is posed onto
// the scan, then each marker candidate of a segment is paired with the
// nearest scan triangle that the posed segment covers.
//
// The pose fit, with Ceres, over ArticulatedTemplate's parameters (a global
// similarity, a rotation and a scale per bone):
//   - anchors (a few named pairs: head, hands, feet, pelvis), when given,
//     pull their template triangles onto their scan triangles; without them
//     the scan must stand in the template's rest pose and axes (y up, facing
//     +z, as `scanimate scan` writes), and a bounding-box alignment starts it;
//   - then rounds of articulated ICP: sampled template points to their
//     nearest scan point and sampled scan points to their nearest template
//     point (point-to-plane, the worst correspondences trimmed), refreshed
//     each round, with priors keeping rotations and scales near the start.
// Parts of the scan that are not body (a pedestal, a fragment) are found and
// kept at rest (retarget::FixUnmarkedComponents).
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::correspond {

struct SuggestOptions {
  // Marker candidates per segment (tracking::TemplateMarkerTriangles): 96 in
  // all, as `scanimate scan` suggests.
  int markers_per_segment = 6;
  // Articulated ICP rounds after the start.
  int rounds = 10;
  // Points sampled per direction and round.
  int samples = 2000;
  // A marker is unsure when its scan triangle lies farther than this from
  // the posed template (a fraction of the scan body's height; or 3 times the
  // fit's RMS distance, when that is more), or faces more than 60 degrees
  // away from it.
  double unsure_distance = 0.02;

  bool IsValid(std::string* why) const;
};

struct Suggestion {
  retarget::Correspondences correspondences;  // validated against both meshes
  std::vector<std::string> notes;             // what was done, a line each
  std::vector<int> unsure;                    // indices into correspondences.pairs
  ArticulatedPose pose;                       // the template posed onto the scan
  Vertices posed_template;                    // the template in that pose
  double fit_rms = 0;      // template points to the scan after the fit (scan units)
  double body_height = 0;  // the scan body's height (scan units)
  double anchor_rms = 0;   // anchors' residual after the fit (0 without anchors)
};

// anchors: pairs in the template's and the scan's triangles (may be empty:
// the scan is in the rest pose). `output` names the result in messages.
// Throws InputError when an anchor is out of range (naming it), when the
// anchors are too few to place the template (fewer than 3 not in a line), or
// when the result does not validate (ValidateCorrespondences' message).
Suggestion SuggestCorrespondences(const ArticulatedTemplate& body, const Mesh& scan,
                                  const retarget::Correspondences& anchors,
                                  const SuggestOptions& options, const std::string& output);

}  // namespace scanimate::correspond
