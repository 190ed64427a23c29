// scanimate calibrate convert|intrinsics|rig: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {
namespace {

void AddBoardOptions(CLI::App* command, CalibrateCommandOptions* o) {
  command->add_option("--board-json", o->board_json,
                      "The board as the simulator describes it (SESSION/groundtruth/board.json)");
  command->add_option("--checkerboard", o->checkerboard,
                      "A checkerboard of COLSxROWS inner corners, e.g. 4x7");
  command->add_option("--charuco", o->charuco, "A ChArUco board of COLSxROWS squares, e.g. 7x5");
  command->add_option("--square-mm", o->square_mm, "Side of a square, millimetres")
      ->check(FiniteNumber(0.1, 10000));
  command->add_option("--marker-mm", o->marker_mm, "ChArUco: side of a marker, millimetres")
      ->check(FiniteNumber(0.1, 10000));
  command
      ->add_option("--dictionary", o->dictionary,
                   "ChArUco: cv::aruco dictionary number (0: 4x4_50)")
      ->capture_default_str()
      ->check(BoundedCount(0, 20));
  command
      ->add_option("--max-edge-px", o->max_edge_width_px,
                   "Views whose board edges are wider (blurred) are refused")
      ->capture_default_str()
      ->check(FiniteNumber(0.5, 100));
  command
      ->add_option("--detect-side", o->detect_side_px,
                   "The board is searched for on images scaled to at most this side, then refined "
                   "at full size (default: 1280 for intrinsics' images, 640 for sessions' frames)")
      ->check(BoundedCount(320, 8192));
  command->add_option("--report", o->report,
                      "Folder for the report (check: check.txt; live: the coverage PNGs)");
}

void AddCheckOptions(CLI::App* command, CalibrateCommandOptions* o) {
  command
      ->add_option("--moved-px", o->moved_px, "A camera whose median drift is above this has moved")
      ->capture_default_str()
      ->check(FiniteNumber(0.01, 1000));
}

}  // namespace

void AddCalibrateOptions(CLI::App& app, CalibrateCommandOptions* o) {
  CLI::App* sub = app.add_subcommand(
      "calibrate", "Calibrate the rig, or convert calibration files (docs/calibration.md)");
  sub->require_subcommand(1);
  CLI::App* convert = sub->add_subcommand("convert",
                                          "Convert a calibration between scanimate, pose2sim, "
                                          "anipose, caliscope, qualisys and easymocap");
  convert->add_option("IN", o->input, "The calibration to read")->required();
  convert->add_option("OUT", o->output, "The calibration to write")->required();
  convert->add_option("--from", o->from, "IN's format (default: by its name)");
  convert->add_option("--to", o->to, "OUT's format (default: by its name)");
  convert->add_option("--world-up", o->world_up, "The foreign file's world up axis: y, z or keep")
      ->check(CLI::IsMember({"y", "z", "keep"}));
  convert->parse_complete_callback([o] { o->action = CalibrateAction::kConvert; });

  CLI::App* intrinsics =
      sub->add_subcommand("intrinsics", "One camera's intrinsics from images of a board");
  intrinsics->add_option("IMAGES", o->images, "Image files, or folders of them")->required();
  intrinsics->add_option("--camera", o->camera, "The camera's name in the output")
      ->capture_default_str();
  intrinsics->add_option("--out", o->output, "calibration.yaml to write")->required();
  AddBoardOptions(intrinsics, o);
  intrinsics->parse_complete_callback([o] { o->action = CalibrateAction::kIntrinsics; });

  CLI::App* rig = sub->add_subcommand("rig",
                                      "Every camera of a recorded board session: intrinsics, "
                                      "extrinsics, bundle adjustment, report");
  rig->add_option("SESSION", o->input, "The session folder")->required();
  rig->add_option("--out", o->output,
                  "calibration.yaml to write (default: SESSION/calibration.yaml)");
  rig->add_option("--floor", o->floor_frame, "A frame in which the board lies on the floor")
      ->check(BoundedCount(0, 1LL << 40));
  rig->add_flag("--refine-intrinsics", o->refine_intrinsics,
                "Refine the intrinsics in the bundle adjustment");
  rig->add_option("--step", o->step, "Use every n-th frame")
      ->capture_default_str()
      ->check(BoundedCount(1, 100000));
  rig->add_flag("--quiet", o->quiet, "No progress output");
  AddBoardOptions(rig, o);
  rig->parse_complete_callback([o] { o->action = CalibrateAction::kRig; });

  CLI::App* check = sub->add_subcommand(
      "check",
      "Whether a stored calibration still holds: a recorded board session, each camera "
      "against the others (a camera that was bumped drifts)");
  check->add_option("SESSION", o->input, "The board session folder")->required();
  check->add_option("--calibration", o->calibration,
                    "The calibration to check (default: SESSION/calibration.yaml)");
  AddCheckOptions(check, o);
  check->add_option("--step", o->step, "Use every n-th frame")
      ->capture_default_str()
      ->check(BoundedCount(1, 100000));
  check->add_flag("--quiet", o->quiet, "No progress output");
  AddBoardOptions(check, o);
  check->parse_complete_callback([o] { o->action = CalibrateAction::kCheck; });

  CLI::App* live = sub->add_subcommand(
      "live",
      "Wave a board in front of the running rig: per camera coverage and intrinsics "
      "error from the acquire daemons' previews, and drift with --calibration");
  live->add_option("--connect", o->connect,
                   "An acquire daemon's publish endpoint (repeatable; its config needs "
                   "preview.max_side)")
      ->required();
  live->add_option("--calibration", o->calibration,
                   "The stored calibration: cameras' sizes, and each camera's drift against it");
  AddCheckOptions(live, o);
  live->add_option("--seconds", o->seconds, "Stop after this long (0: at SIGINT or SIGTERM)")
      ->capture_default_str()
      ->check(FiniteNumber(0, 1e6));
  live->add_option("--interval", o->interval_s, "Seconds between updates")
      ->capture_default_str()
      ->check(FiniteNumber(0.1, 3600));
  live->add_option("--client-key", o->client_key, "CURVE: this client's .key_secret");
  live->add_option("--server-key", o->server_key, "CURVE: the acquire daemons' public .key");
  AddBoardOptions(live, o);
  live->parse_complete_callback([o] { o->action = CalibrateAction::kLive; });
}

}  // namespace scanimate::app
