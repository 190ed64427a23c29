// scanimate sim: renders a simulated studio session (a generated or MakeHuman
// performer moving in front of the virtual rig) or calibration footage into a
// session folder (docs/sessions.md).
#include <chrono>
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "cli_checks.h"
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

struct SimCommandOptions {
  std::filesystem::path output_folder;
  PerformerChoice performer;
  std::string motion = "generated";
  std::filesystem::path bvh_mapping;
  double duration_s = 12.0;
  std::int64_t frames = 0;
  std::uint32_t seed = 1;
  std::optional<sim::CalibrationBoardKind> calibration_board;  // none: a performer session
  sim::SimulationOptions simulation;
  sim::FaultSpec faults;  // as typed on the command line
  bool quiet = false;
};

// The most rig frames one command renders: an hour at 100 fps.
constexpr long long kMaxFrames = 360000;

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
      progress.emplace("calibration footage", static_cast<std::size_t>(footage.num_frames));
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
  const tracking::MotionClip motion = MakeMotion(o, performer.shape);
  spdlog::info("sim: motion '{}', {} frames at {} fps ({:.1f} s)", o.motion, motion.NumFrames(),
               motion.fps, motion.Duration());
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
      "({:.1f} frame sets/s incl. PNG encoding), {:.1f} MB, renderer {}",
      summary.frame_sets, simulation.calibration().cameras.size(), summary.camera_frames,
      summary.lost_frames, summary.seconds, summary.frame_sets / summary.seconds,
      summary.bytes / 1e6, summary.renderer);
  spdlog::info("sim: session written to {}", o.output_folder.string());
  return kExitOk;
}

}  // namespace

CommandRunner AddSimCommand(CLI::App& app) {
  auto o = std::make_shared<SimCommandOptions>();
  CLI::App* sub =
      app.add_subcommand("sim", "Render a simulated studio session (or calibration footage)");
  sub->add_option("--out", o->output_folder,
                  "Session folder to create (must not exist or be empty)")
      ->required();
  AddPerformerOptions(sub, &o->performer);
  sub->add_option("--motion", o->motion, "generated (a walk with turns) or a BVH file")
      ->capture_default_str();
  sub->add_option("--bvh-mapping", o->bvh_mapping,
                  "JSON mapping of BVH joints onto the template (default: detect)")
      ->check(CLI::ExistingFile);
  sub->add_option("--duration", o->duration_s, "Length of the generated motion, seconds")
      ->check(FiniteNumber(0, 3600))
      ->capture_default_str();
  sub->add_option("--frames", o->frames, "Rig frames to render (0: the whole motion)")
      ->check(BoundedCount(0, kMaxFrames))
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "Seed of the motion, clocks and faults")
      ->check(BoundedCount(0, 4294967295LL))
      ->capture_default_str();
  AddChoice(sub, "--calibration-board", o->calibration_board,
            {{"charuco", sim::CalibrationBoardKind::kCharuco},
             {"checkerboard", sim::CalibrationBoardKind::kCheckerboard}},
            "Write calibration footage of this board instead of a performer");
  sim::RigOptions& rig = o->simulation.rig;
  sub->add_option("--cameras", rig.num_cameras, "Cameras on the circle (1..64)")
      ->check(BoundedCount(1, 64))
      ->capture_default_str();
  sub->add_option("--width", rig.width, "Image width (16..1920)")
      ->check(BoundedCount(16, 1920))
      ->capture_default_str();
  sub->add_option("--height", rig.height, "Image height (16..1200)")
      ->check(BoundedCount(16, 1200))
      ->capture_default_str();
  sub->add_option("--fps", rig.fps, "Frame rate")
      ->check(FiniteNumber(0, 1000))
      ->capture_default_str();
  sub->add_option("--radius", rig.radius_m, "Camera circle radius, m")
      ->check(FiniteNumber())
      ->capture_default_str();
  sub->add_option("--camera-height", rig.camera_height_m, "Camera height, m")
      ->check(FiniteNumber())
      ->capture_default_str();
  sub->add_option("--fov", rig.horizontal_fov_deg, "Horizontal field of view, degrees")
      ->check(FiniteNumber(1, 179))
      ->capture_default_str();
  sub->add_option("--k1", rig.k1, "Radial distortion k1")
      ->check(FiniteNumber())
      ->capture_default_str();
  sub->add_option("--k2", rig.k2, "Radial distortion k2")
      ->check(FiniteNumber())
      ->capture_default_str();
  sim::StudioOptions& studio = o->simulation.studio;
  sub->add_option("--noise", studio.sensor_noise_sigma, "Sensor noise, 8-bit levels")
      ->check(FiniteNumber(0, 255))
      ->capture_default_str();
  sub->add_flag("--bayer", studio.bayer, "Write raw BGGR Bayer frames instead of colour");
  sub->add_flag("--write-performer-meshes", o->simulation.write_performer_meshes,
                "Also write the posed performer per frame (ground truth, large)");
  sim::FaultSpec& faults = o->faults;
  sub->add_option("--drop-rate", faults.drop_rate, "Fault: chance each camera frame is lost")
      ->check(FiniteNumber(0, 1))
      ->capture_default_str();
  sub->add_option("--jitter-ms", faults.jitter_ms, "Fault: host timestamp jitter, +- ms")
      ->check(FiniteNumber(0, 1000))
      ->capture_default_str();
  sub->add_option("--clock-offset-s", faults.clock_offset_s,
                  "Fault: camera clock offsets within +- s")
      ->check(FiniteNumber(0, 1e6))
      ->capture_default_str();
  sub->add_option("--clock-drift-ppm", faults.clock_drift_ppm,
                  "Fault: camera clock drift within +- ppm")
      ->check(FiniteNumber(0, 10000))
      ->capture_default_str();
  sub->add_option("--dark", faults.dark, "Fault: CAM:FROM[:UNTIL] frames of a camera are black");
  sub->add_option("--disconnect", faults.disconnect,
                  "Fault: CAM:FROM[:UNTIL] a camera delivers nothing");
  sub->add_option("--lighting-change", faults.lighting_change,
                  "Fault: FRAME:GAIN the light changes from FRAME on");
  sub->add_option("--flicker", faults.flicker, "Fault: exposure flicker amplitude (0..0.9)")
      ->check(FiniteNumber(0, 0.9))
      ->capture_default_str();
  sub->add_flag("--quiet", o->quiet, "No progress output");
  return [o]() { return RunSim(*o); };
}

}  // namespace scanimate::app
