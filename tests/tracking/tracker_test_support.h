#pragma once
// Simulated silhouettes for the tracker tests: generated performers walking
// in front of the default 8-camera rig at a small image size, ground-truth
// masks rendered once per test binary.
#include <cstdint>
#include <vector>

#include "scanimate/sim/people.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {

struct SimulatedClip {
  Calibration calibration;
  sim::Person performer;
  std::vector<PoseVector> poses;      // the performer's skeleton pose per frame
  std::vector<TrackingFrame> frames;  // the true silhouettes
};

// Renders `frames` frames of the generated walk (or of the given poses).
SimulatedClip SimulateWalk(sim::PersonPreset preset, int frames, int width, int height,
                           std::int64_t first_frame = 0);
SimulatedClip SimulatePoses(sim::PersonPreset preset, const std::vector<PoseVector>& poses,
                            int width, int height);

// The performer's true shape with girths scaled to its height.
PerformerShape TrueShape(const sim::Person& performer);

// Mean and largest distance (metres) between the joints of two skeletons.
struct JointError {
  double mean = 0.0;
  double max = 0.0;
};
JointError JointDistance(const Skeleton& truth, const PoseVector& true_pose, const Skeleton& fitted,
                         const PoseVector& fitted_pose);

// Skips the test without an EGL display.
bool OpenGlMissing(std::string* why);

}  // namespace scanimate::tracking
