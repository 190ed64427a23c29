#pragma once
// A motion of the template skeleton (skeleton.h), one pose per frame, and its
// export as a BVH file of the template skeleton: what the simulator plays
// and what the tracker writes.
#include <vector>

#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate::tracking {

// A motion of the template skeleton: one pose per frame at `fps`.
struct MotionClip {
  double fps = 25.0;
  std::vector<PoseVector> poses;
  BodyShape shape;  // the skeleton the poses are for

  int NumFrames() const { return static_cast<int>(poses.size()); }
  // Seconds from the first to the last frame: (#frames - 1) / fps.
  double Duration() const;
};

// The clip as a BVH of the template skeleton: joints named by JointName, in
// bone order, offsets from the clip's BodyShape (metres), the root with
// Xposition Yposition Zposition, every joint three rotation channels in the
// order of its degrees of freedom (padded with the unused axes, always
// zero), End Sites at the top of the head, hand tips and toe tips. Its joint
// positions are exactly the template's (Skeleton::JointPositions). Throws
// std::invalid_argument when the clip's fps is not positive (a bug).
BvhMotion TemplateMotionToBvh(const MotionClip& clip);

}  // namespace scanimate::tracking
