#include "tracker_test_support.h"

#include <algorithm>

#include "scanimate/sim/motion.h"

namespace scanimate::tracking {
namespace {

sim::Person MakePerformer(sim::PersonPreset preset) {
  sim::PersonOptions options;
  options.preset = preset;
  options.target_triangles = 20000;
  return sim::GeneratePerson(options);
}

SimulatedClip Render(sim::Person performer, const MotionClip& motion, int frames, int width,
                     int height, std::int64_t first_frame) {
  sim::SimulationOptions options;
  options.rig.width = width;
  options.rig.height = height;
  options.write_template = false;
  sim::StudioSimulation simulation(performer, motion, options);
  SimulatedClip clip;
  clip.calibration = simulation.calibration();
  clip.performer = std::move(performer);
  sim::SimulatedFrameSet set;
  for (int f = 0; f < frames; ++f) {
    simulation.RenderFrameSet(first_frame + f, &set);
    TrackingFrame frame;
    frame.frame_index = set.frame_index;
    for (const auto& camera : set.cameras) frame.masks.push_back(camera.silhouette.clone());
    clip.frames.push_back(std::move(frame));
    clip.poses.push_back(set.pose);
  }
  return clip;
}

}  // namespace

SimulatedClip SimulateWalk(sim::PersonPreset preset, int frames, int width, int height,
                           std::int64_t first_frame) {
  sim::Person performer = MakePerformer(preset);
  sim::WalkOptions walk;
  walk.duration_s = std::max(2.0, (first_frame + frames + 2) / walk.fps);
  walk.shape = performer.shape;
  return Render(std::move(performer), sim::GenerateWalk(walk), frames, width, height, first_frame);
}

SimulatedClip SimulatePoses(sim::PersonPreset preset, const std::vector<PoseVector>& poses,
                            int width, int height) {
  sim::Person performer = MakePerformer(preset);
  MotionClip motion;
  motion.fps = 25.0;
  motion.poses = poses;
  motion.shape = performer.shape;
  return Render(std::move(performer), motion, static_cast<int>(poses.size()), width, height, 0);
}

PerformerShape TrueShape(const sim::Person& performer) {
  PerformerShape shape;
  shape.skeleton = performer.shape;
  shape.girths = SegmentGirths().ScaledGirths(performer.shape.Height() / BodyShape().Height());
  return shape;
}

JointError JointDistance(const Skeleton& truth, const PoseVector& true_pose, const Skeleton& fitted,
                         const PoseVector& fitted_pose) {
  const auto a = truth.JointPositions(true_pose);
  const auto b = fitted.JointPositions(fitted_pose);
  JointError error;
  for (int j = 0; j < kNumBones; ++j) {
    const double d = (a[j] - b[j]).norm();
    error.mean += d / kNumBones;
    error.max = std::max(error.max, d);
  }
  return error;
}

bool OpenGlMissing(std::string* why) { return !sim::HeadlessOpenGlAvailable(why); }

}  // namespace scanimate::tracking
