#pragma once
// The page's preview: the scan retargeted, with the markers being placed, to
// a few test poses of the template (arms raised, a knee bent, a turn), so a
// bad marker shows before a take is retargeted with it.
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::correspond {

struct TestPose {
  std::string name;      // e.g. "arms raised"
  ArticulatedPose pose;  // of the template
};

// The test poses, relative to the template's reference pose.
std::vector<TestPose> TestPoses(const ArticulatedTemplate& body);

struct PreviewFrame {
  std::string name;
  Vertices scan;  // the deformed scan, #V of the scan by 3
};

// Retargets `scan` to every test pose (the retarget core's direct method:
// nothing is precomputed that a changed marker would invalidate). Throws
// InputError when the correspondences do not validate against the meshes.
std::vector<PreviewFrame> RetargetToTestPoses(const ArticulatedTemplate& body, const Mesh& scan,
                                              const retarget::Correspondences& correspondences);

}  // namespace scanimate::correspond
