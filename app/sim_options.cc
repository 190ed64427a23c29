// scanimate sim: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"
#include "performer_options.h"

namespace scanimate::app {
namespace {

// The most rig frames one command renders: an hour at 100 fps.
constexpr long long kMaxFrames = 360000;

}  // namespace

void AddSimOptions(CLI::App& app, SimCommandOptions* o) {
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
  sub->add_flag("--centre-motion", o->centre_motion,
                "Move the motion so that the path of its rendered frames is centred on the rig "
                "(a BVH walk starts at the centre and may walk out of the volume)");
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
}

}  // namespace scanimate::app
