// scanimate sim: renders a simulated studio session (a generated or MakeHuman
// performer moving in front of the virtual rig) or calibration footage into a
// session folder (docs/sessions.md).
#include <charconv>
#include <chrono>
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "performer_options.h"
#include "scanimate/core/error.h"
#include "scanimate/core/progress.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/sim/studio.h"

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
  std::string calibration_board;  // empty: a performer session
  sim::SimulationOptions simulation;
  // Faults as typed on the command line.
  double drop_rate = 0;
  double jitter_ms = 0;
  double clock_offset_s = 0;
  double clock_drift_ppm = 0;
  std::vector<std::string> dark;
  std::vector<std::string> disconnect;
  std::string lighting_change;
  double flicker = 0;
  bool quiet = false;
};

// "CAM:FROM[:UNTIL]" -> camera and frame range; UNTIL -1 means to the end.
struct CameraRange {
  int camera;
  std::int64_t from;
  std::int64_t until;
};

template <typename T>
T ParseNumber(std::string_view text, const std::string& option) {
  T value{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) {
    throw InputError(option + ": '" + std::string(text) + "' is not a number");
  }
  return value;
}

CameraRange ParseCameraRange(const std::string& text, const std::string& option, int num_cameras) {
  std::vector<std::string_view> parts;
  std::string_view rest = text;
  while (true) {
    const std::size_t colon = rest.find(':');
    parts.push_back(rest.substr(0, colon));
    if (colon == std::string_view::npos) break;
    rest.remove_prefix(colon + 1);
  }
  if (parts.size() < 2 || parts.size() > 3)
    throw InputError(option + ": expected CAM:FROM[:UNTIL], got '" + text + "'");
  CameraRange range{ParseNumber<int>(parts[0], option), ParseNumber<std::int64_t>(parts[1], option),
                    parts.size() == 3 ? ParseNumber<std::int64_t>(parts[2], option) : -1};
  if (range.camera < 0 || range.camera >= num_cameras) {
    throw InputError(option + ": camera " + std::to_string(range.camera) + " is not in 0.." +
                     std::to_string(num_cameras - 1));
  }
  if (range.from < 0 || (range.until >= 0 && range.until <= range.from)) {
    throw InputError(option + ": the frame range of '" + text + "' is empty or negative");
  }
  return range;
}

sim::FaultOptions MakeFaults(const SimCommandOptions& o) {
  const int n = o.simulation.rig.num_cameras;
  sim::FaultOptions faults =
      sim::FaultOptions::RandomClocks(n, o.clock_offset_s, o.clock_drift_ppm, o.seed);
  for (sim::CameraFaults& camera : faults.cameras) camera.drop_probability = o.drop_rate;
  faults.timestamp_jitter_s = o.jitter_ms * 1e-3;
  faults.flicker_amplitude = o.flicker;
  for (const std::string& text : o.dark) {
    const CameraRange range = ParseCameraRange(text, "--dark", n);
    faults.cameras[range.camera].dark_from_frame = range.from;
    faults.cameras[range.camera].dark_until_frame = range.until;
  }
  for (const std::string& text : o.disconnect) {
    const CameraRange range = ParseCameraRange(text, "--disconnect", n);
    faults.cameras[range.camera].disconnect_from_frame = range.from;
    faults.cameras[range.camera].reconnect_at_frame = range.until;
  }
  if (!o.lighting_change.empty()) {
    const std::size_t colon = o.lighting_change.find(':');
    if (colon == std::string::npos) throw InputError("--lighting-change: expected FRAME:GAIN");
    faults.lighting_change_frame = ParseNumber<std::int64_t>(
        std::string_view(o.lighting_change).substr(0, colon), "--lighting-change");
    faults.lighting_change_gain = ParseNumber<double>(
        std::string_view(o.lighting_change).substr(colon + 1), "--lighting-change");
  }
  std::string why;
  if (!faults.IsValid(&why)) throw InputError(why);
  return faults;
}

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
  SimCommandOptions o = o_in;
  o.simulation.faults = MakeFaults(o);
  std::string why;
  if (!o.calibration_board.empty()) {
    sim::CalibrationFootageOptions footage;
    footage.rig = o.simulation.rig;
    footage.studio = o.simulation.studio;
    if (o.calibration_board == "charuco") {
      footage.board = sim::CalibrationBoardKind::kCharuco;
    } else if (o.calibration_board == "checkerboard") {
      footage.board = sim::CalibrationBoardKind::kCheckerboard;
    } else {
      throw InputError("--calibration-board: expected charuco or checkerboard, got '" +
                       o.calibration_board + "'");
    }
    footage.num_frames = o.frames > 0 ? o.frames : 120;
    footage.seed = o.seed;
    if (!footage.IsValid(&why)) throw InputError(why);
    std::optional<Progress> progress;
    if (!o.quiet)
      progress.emplace("calibration footage", static_cast<std::size_t>(footage.num_frames));
    const sim::SimulationSummary summary =
        sim::WriteCalibrationSession(footage, o.output_folder, progress ? &*progress : nullptr);
    if (progress) progress->Done();
    spdlog::info(
        "sim: {} frames of {} cameras with a {} board in {:.1f} s ({:.1f} frame sets/s), {:.1f} "
        "MB, renderer {}",
        summary.frame_sets, footage.rig.num_cameras, o.calibration_board, summary.seconds,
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
                  "JSON mapping of BVH joints onto the template (default: detect)");
  sub->add_option("--duration", o->duration_s, "Length of the generated motion, seconds")
      ->capture_default_str();
  sub->add_option("--frames", o->frames, "Rig frames to render (0: the whole motion)")
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "Seed of the motion, clocks and faults")
      ->capture_default_str();
  sub->add_option("--calibration-board", o->calibration_board,
                  "charuco | checkerboard: write calibration footage instead of a performer");
  sim::RigOptions& rig = o->simulation.rig;
  sub->add_option("--cameras", rig.num_cameras, "Cameras on the circle")->capture_default_str();
  sub->add_option("--width", rig.width, "Image width")->capture_default_str();
  sub->add_option("--height", rig.height, "Image height")->capture_default_str();
  sub->add_option("--fps", rig.fps, "Frame rate")->capture_default_str();
  sub->add_option("--radius", rig.radius_m, "Camera circle radius, m")->capture_default_str();
  sub->add_option("--camera-height", rig.camera_height_m, "Camera height, m")
      ->capture_default_str();
  sub->add_option("--fov", rig.horizontal_fov_deg, "Horizontal field of view, degrees")
      ->capture_default_str();
  sub->add_option("--k1", rig.k1, "Radial distortion k1")->capture_default_str();
  sub->add_option("--k2", rig.k2, "Radial distortion k2")->capture_default_str();
  sim::StudioOptions& studio = o->simulation.studio;
  sub->add_option("--noise", studio.sensor_noise_sigma, "Sensor noise, 8-bit levels")
      ->capture_default_str();
  sub->add_flag("--bayer", studio.bayer, "Write raw BGGR Bayer frames instead of colour");
  sub->add_flag("--write-performer-meshes", o->simulation.write_performer_meshes,
                "Also write the posed performer per frame (ground truth, large)");
  sub->add_option("--drop-rate", o->drop_rate, "Fault: chance each camera frame is lost")
      ->capture_default_str();
  sub->add_option("--jitter-ms", o->jitter_ms, "Fault: host timestamp jitter, +- ms")
      ->capture_default_str();
  sub->add_option("--clock-offset-s", o->clock_offset_s, "Fault: camera clock offsets within +- s")
      ->capture_default_str();
  sub->add_option("--clock-drift-ppm", o->clock_drift_ppm,
                  "Fault: camera clock drift within +- ppm")
      ->capture_default_str();
  sub->add_option("--dark", o->dark, "Fault: CAM:FROM[:UNTIL] frames of a camera are black");
  sub->add_option("--disconnect", o->disconnect,
                  "Fault: CAM:FROM[:UNTIL] a camera delivers nothing");
  sub->add_option("--lighting-change", o->lighting_change,
                  "Fault: FRAME:GAIN the light changes from FRAME on");
  sub->add_option("--flicker", o->flicker, "Fault: exposure flicker amplitude (0..0.9)")
      ->capture_default_str();
  sub->add_flag("--quiet", o->quiet, "No progress output");
  return [o]() { return RunSim(*o); };
}

}  // namespace scanimate::app
