// scanimate sim: renders a simulated studio session (a generated or MakeHuman
// performer moving in front of the virtual rig) or calibration footage into a
// session folder (docs/sessions.md). Its options: sim_options.cc.
#include <algorithm>
#include <chrono>
#include <optional>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "performer_options.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/progress.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/bvh.h"

namespace scanimate::app {
using tracking::BodyShape;

namespace {

std::string BoardName(sim::CalibrationBoardKind board) {
  return board == sim::CalibrationBoardKind::kCharuco ? "charuco" : "checkerboard";
}

// Removes the output folder when the command fails after creating it, so a
// failed run leaves nothing behind (a folder that existed before is kept).
class RemoveOutputOnFailure {
 public:
  explicit RemoveOutputOnFailure(std::filesystem::path folder)
      : folder_(std::move(folder)), existed_(std::filesystem::exists(folder_)) {}
  ~RemoveOutputOnFailure() {
    if (done_ || existed_) return;
    std::error_code ignored;
    std::filesystem::remove_all(folder_, ignored);
  }
  RemoveOutputOnFailure(const RemoveOutputOnFailure&) = delete;
  RemoveOutputOnFailure& operator=(const RemoveOutputOnFailure&) = delete;
  void Done() { done_ = true; }

 private:
  std::filesystem::path folder_;
  bool existed_;
  bool done_ = false;
};

tracking::MotionClip MakeMotion(const SimCommandOptions& o, const BodyShape& performer_shape) {
  if (o.motion == "generated") {
    sim::WalkOptions walk;
    walk.duration_s = o.duration_s;
    walk.fps = o.simulation.rig.fps;
    walk.seed = o.seed;
    walk.shape = performer_shape;
    std::string why;
    if (!walk.IsValid(&why)) throw InputError(why);
    return sim::GenerateWalk(walk);
  }
  const tracking::BvhMotion bvh = tracking::ReadBvh(o.motion);
  const sim::BvhMapping mapping =
      o.bvh_mapping.empty() ? sim::DetectBvhMapping(bvh) : sim::ReadBvhMapping(o.bvh_mapping);
  sim::BvhImportOptions import;
  import.shape = performer_shape;
  import.performer_height_m = performer_shape.Height();
  return sim::ImportBvh(bvh, mapping, import);
}

// Moves every frame's root translation (x and z: the floor plane) by the
// same amount, so that the first `frames` frames' (0: all) path has its
// bounding box's centre over the rig's centre; returns the move (m).
Eigen::Vector2d CentreMotion(tracking::MotionClip* clip, std::int64_t frames) {
  const std::size_t n =
      frames > 0 ? std::min<std::size_t>(clip->poses.size(), frames) : clip->poses.size();
  if (n == 0) return Eigen::Vector2d::Zero();
  Eigen::Vector2d low(clip->poses[0][0], clip->poses[0][2]), high = low;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d floor(clip->poses[k][0], clip->poses[k][2]);
    low = low.cwiseMin(floor);
    high = high.cwiseMax(floor);
  }
  const Eigen::Vector2d move = -0.5 * (low + high);
  for (tracking::PoseVector& pose : clip->poses) {
    pose[0] += move.x();
    pose[2] += move.y();
  }
  return move;
}

}  // namespace

int RunSim(const SimCommandOptions& o_in) {
  // Validate first, create last: the output location and every option are
  // checked before any rendering, and a failed run removes what it created.
  CheckOutputLocation(o_in.output_folder, "--out");
  SimCommandOptions o = o_in;
  o.simulation.faults = sim::MakeFaultOptions(o.faults, o.simulation.rig.num_cameras, o.seed);
  std::string why;
  RemoveOutputOnFailure cleanup(o.output_folder);
  if (o.calibration_board) {
    sim::CalibrationFootageOptions footage;
    footage.rig = o.simulation.rig;
    footage.studio = o.simulation.studio;
    footage.board = *o.calibration_board;
    footage.num_frames = o.frames > 0 ? o.frames : 120;
    footage.seed = o.seed;
    if (!footage.IsValid(&why)) throw InputError(why);
    std::optional<Progress> progress;
    if (!o.quiet)
      progress.emplace("calibration footage", static_cast<std::size_t>(footage.frame_sets()));
    const sim::SimulationSummary summary =
        sim::WriteCalibrationSession(footage, o.output_folder, progress ? &*progress : nullptr);
    if (progress) progress->Done();
    cleanup.Done();
    spdlog::info(
        "sim: {} frames of {} cameras with a {} board in {:.1f} s ({:.1f} frame sets/s), {:.1f} "
        "MB, renderer {}",
        summary.frame_sets, footage.rig.num_cameras, BoardName(footage.board), summary.seconds,
        summary.frame_sets / summary.seconds, summary.bytes / 1e6, summary.renderer);
    spdlog::info("sim: calibration session written to {}", o.output_folder.string());
    return kExitOk;
  }

  if (!o.simulation.IsValid(&why)) throw InputError(why);
  const auto performer_start = std::chrono::steady_clock::now();
  sim::Person performer = MakePerformer(o.performer);
  const double performer_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - performer_start).count();
  spdlog::info("sim: performer '{}', {:.2f} m, {} triangles ({:.1f} s)", performer.name,
               performer.shape.Height(), performer.rest_mesh.F.rows(), performer_seconds);
  tracking::MotionClip motion = MakeMotion(o, performer.shape);
  spdlog::info("sim: motion '{}', {} frames at {} fps ({:.1f} s)", o.motion, motion.NumFrames(),
               motion.fps, motion.Duration());
  if (o.centre_motion) {
    const Eigen::Vector2d move = CentreMotion(&motion, o.frames);
    spdlog::info("sim: motion moved by ({:.2f}, {:.2f}) m on the floor to centre its path",
                 move.x(), move.y());
  }
  o.simulation.num_frames = o.frames;
  sim::StudioSimulation simulation(std::move(performer), motion, o.simulation);
  std::optional<Progress> progress;
  if (!o.quiet)
    progress.emplace("simulated session", static_cast<std::size_t>(simulation.num_frames()));
  const sim::SimulationSummary summary =
      sim::WriteSimulatedSession(simulation, o.output_folder, progress ? &*progress : nullptr);
  if (progress) progress->Done();
  cleanup.Done();
  spdlog::info(
      "sim: {} frame sets x {} cameras ({} frames written, {} lost to faults) in {:.1f} s "
      "({:.1f} frame sets/s written; the renderer alone {:.1f}/s), {:.1f} MB, renderer {}",
      summary.frame_sets, simulation.calibration().cameras.size(), summary.camera_frames,
      summary.lost_frames, summary.seconds, summary.frame_sets / summary.seconds,
      summary.frame_sets / std::max(summary.render_seconds, 1e-9), summary.bytes / 1e6,
      summary.renderer);
  spdlog::info("sim: session written to {}", o.output_folder.string());
  return kExitOk;
}

}  // namespace scanimate::app
