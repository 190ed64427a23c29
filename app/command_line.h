#pragma once
// The whole `scanimate` command line. Every subcommand has two halves, in
// two files, so that the command line can be built and parsed without
// running anything (tests/fuzz/fuzz_command_line.cc parses random argument
// vectors with it):
//
//   <name>_options.cc  void Add<Name>Options(CLI::App& app, <Name>CommandOptions* o)
//                      adds the subcommand, its options and their parse-time
//                      checks (cli_checks.h). It reads, opens and creates
//                      nothing, and links no library code.
//   <name>_command.cc  int Run<Name>(const <Name>CommandOptions& o)
//                      runs it once parsed; returns the exit code (commands.h).
//
// A new subcommand adds its options struct and the two declarations below,
// a line in AddCommands (command_line.cc) and one in main.cc's table.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "scanimate/acquisition/recorder.h"
#include "scanimate/live/live.h"
#include "scanimate/retarget/offline.h"
#include "scanimate/sim/calibration_board.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sim/performer_spec.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/track_session.h"

namespace scanimate::app {

// `scanimate retarget`: a template motion onto a target scan, offline, or
// the retarget daemon (--config retarget.yaml).
struct RetargetCommandOptions {
  std::filesystem::path config;  // retarget.yaml: run the daemon
  retarget::OfflineRetargetJob job;
  bool quiet = false;
  bool profile = false;  // print the per-phase medians
};
void AddRetargetOptions(CLI::App& app, RetargetCommandOptions* o);
int RunRetarget(const RetargetCommandOptions& o);

// `scanimate example`: a generated retarget input.
struct ExampleCommandOptions {
  std::filesystem::path output_folder;
  int segments = 6;
  int frames = 250;  // 10 s at 25 fps
  int target_triangles = 50000;
  int markers_per_segment = 8;
  unsigned seed = 1;
};
void AddExampleOptions(CLI::App& app, ExampleCommandOptions* o);
int RunExample(const ExampleCommandOptions& o);

// `scanimate sim`: a simulated studio session or calibration footage.
struct SimCommandOptions {
  std::filesystem::path output_folder;
  sim::PerformerSpec performer;
  std::string motion = "generated";
  std::filesystem::path bvh_mapping;
  double duration_s = 12.0;
  std::int64_t frames = 0;
  std::uint32_t seed = 1;
  // The root's path over the rendered frames moved so that its horizontal
  // extent is centred on the rig (a BVH walk starts at the centre and may
  // leave the volume); off: the motion as generated or imported.
  bool centre_motion = false;
  std::optional<sim::CalibrationBoardKind> calibration_board;  // none: a performer session
  sim::SimulationOptions simulation;
  sim::FaultSpec faults;  // as typed on the command line
  bool quiet = false;
};
void AddSimOptions(CLI::App& app, SimCommandOptions* o);
int RunSim(const SimCommandOptions& o);

// `scanimate scan`: a generated body scan (and correspondences onto it).
struct ScanCommandOptions {
  std::filesystem::path output_folder;
  // A scan is someone else than sim's default performer, at scan resolution.
  sim::PerformerSpec performer = [] {
    sim::PerformerSpec scan;
    scan.performer = "tall_slim";
    scan.triangles = 100000;
    return scan;
  }();
  std::filesystem::path template_session;
  int markers_per_segment = 6;
};
void AddScanOptions(CLI::App& app, ScanCommandOptions* o);
int RunScan(const ScanCommandOptions& o);

// `scanimate acquire`: the acquire daemon of this capture host.
struct AcquireCommandOptions {
  std::filesystem::path config;  // acquire.yaml
};
void AddAcquireOptions(CLI::App& app, AcquireCommandOptions* o);
int RunAcquire(const AcquireCommandOptions& o);

// `scanimate record`: the cameras of an acquire.yaml into a session.
struct RecordCommandOptions {
  std::filesystem::path config;  // acquire.yaml
  acquisition::RecordOptions record;
};
void AddRecordOptions(CLI::App& app, RecordCommandOptions* o);
int RunRecord(const RecordCommandOptions& o);

// `scanimate track`: a session tracked offline, or the tracker daemon.
enum class RestPoseChoice { kA, kT };
struct TrackCommandOptions {
  std::filesystem::path config;   // track.yaml: run the daemon
  tracking::TrackSessionJob job;  // SESSION --out DIR: track offline
  RestPoseChoice rest_pose = RestPoseChoice::kA;
  bool quiet = false;
};
void AddTrackOptions(CLI::App& app, TrackCommandOptions* o);
int RunTrack(const TrackCommandOptions& o);

// `scanimate session info|check|export`: look at a recorded session.
enum class SessionAction { kInfo, kCheck, kExport };
struct SessionCommandOptions {
  SessionAction action = SessionAction::kInfo;
  std::filesystem::path session;
  std::string camera;         // export: a camera's name or rig index
  std::filesystem::path out;  // export: a folder for PNGs
  int max_errors = 20;        // check: damaged frames listed before it only counts
  bool quiet = false;
};
void AddSessionOptions(CLI::App& app, SessionCommandOptions* o);
int RunSession(const SessionCommandOptions& o);

// `scanimate calibrate convert|intrinsics|rig`: calibration files of other
// tools, one camera's intrinsics from board images, a session's rig.
enum class CalibrateAction { kConvert, kIntrinsics, kRig, kCheck, kLive };
struct CalibrateCommandOptions {
  CalibrateAction action = CalibrateAction::kConvert;
  std::filesystem::path input;                // convert: IN; rig: the session
  std::filesystem::path output;               // convert: OUT; else the calibration.yaml to write
  std::string from, to;                       // convert: format names (empty: by file name)
  std::string world_up;                       // convert: the foreign side's up (y, z, keep)
  std::vector<std::filesystem::path> images;  // intrinsics: image files or folders
  std::string camera = "cam0";                // intrinsics: its name in the output
  std::filesystem::path board_json;           // the board as the simulator writes it
  std::string checkerboard;                   // inner corners "4x7"
  std::string charuco;                        // squares "7x5"
  double square_mm = 0;                       // square side
  double marker_mm = 0;                       // ChArUco marker side
  int dictionary = 0;                         // ChArUco cv::aruco dictionary
  double max_edge_width_px = 6.0;             // blurred views refused
  int detect_side_px = 0;                     // the coarse search's image side (0: the default)
  std::filesystem::path report;               // folder for the report and PNGs
  std::int64_t floor_frame = -1;              // rig: the board lies on the floor (-1: fitted)
  bool refine_intrinsics = false;             // rig: intrinsics in the bundle adjustment
  int step = 1;                               // rig, check: every n-th frame
  bool quiet = false;
  std::filesystem::path calibration;  // check, live: the stored calibration
  double moved_px = 2.0;              // check, live: drift that means a camera moved
  std::vector<std::string> connect;   // live: acquire daemons' publish endpoints
  double seconds = 0;                 // live: then stop (0: until SIGINT/SIGTERM)
  double interval_s = 1.0;            // live: between printed updates
  std::filesystem::path client_key;   // live: CURVE, this client's .key_secret
  std::filesystem::path server_key;   // live: CURVE, the daemons' public .key
};
void AddCalibrateOptions(CLI::App& app, CalibrateCommandOptions* o);
int RunCalibrate(const CalibrateCommandOptions& o);
// `scanimate status`: every daemon's control socket, one screen or --json.
struct StatusCommandOptions {
  std::filesystem::path config_folder = "/etc/scanimate";  // the daemons' configs
  bool config_folder_given = false;
  std::vector<std::string> acquire;  // control endpoints given on the command line
  std::vector<std::string> tracker;
  std::vector<std::string> retarget;
  std::filesystem::path client_key;  // CURVE: our .key_secret
  bool json = false;                 // print once as JSON
  double interval_s = 1.0;           // between refreshes
  int count = 0;                     // refreshes, then exit; 0: until interrupted
  int timeout_ms = 500;              // the most each round waits for the answers
};
void AddStatusOptions(CLI::App& app, StatusCommandOptions* o);
int RunStatus(const StatusCommandOptions& o);

// `scanimate live`: a recorded session through the real daemons, live
// (live/live.h).
struct LiveCommandOptions {
  live::LiveOptions run;
  std::string crash;  // "DAEMON@SECONDS" (parsed into run.crash when run)
  bool json = false;  // print the report as one JSON line last
};
void AddLiveOptions(CLI::App& app, LiveCommandOptions* o);
int RunLive(const LiveCommandOptions& o);

// `scanimate correspond`: the correspondence page's server, or `suggest`:
// suggested correspondences for a scan (docs/correspond.md).
struct CorrespondCommandOptions {
  bool suggest = false;                   // `correspond suggest`
  std::filesystem::path template_folder;  // a session or a tracker output
  std::filesystem::path scan;             // the scan (OBJ, PLY)
  std::filesystem::path correspondences;  // serve: read and saved to
  std::string listen = "127.0.0.1:8080";  // serve: HOST:PORT (port 0: any)
  std::filesystem::path web_root;         // serve: the built page (empty: the built-in one)
  std::filesystem::path out;              // suggest: the JSON written
  std::filesystem::path anchors;          // suggest: a few named pairs (empty: rest pose)
  std::filesystem::path posed_template;   // suggest: the template as posed onto the scan
  int markers_per_segment = 6;
};
void AddCorrespondOptions(CLI::App& app, CorrespondCommandOptions* o);
int RunCorrespond(const CorrespondCommandOptions& o);

// What a parse fills in: the options before the subcommand, and every
// subcommand's (only the chosen one's are used).
struct CommandLineOptions {
  bool verbose = false;
  RetargetCommandOptions retarget;
  ExampleCommandOptions example;
  SimCommandOptions sim;
  ScanCommandOptions scan;
  AcquireCommandOptions acquire;
  RecordCommandOptions record;
  TrackCommandOptions track;
  SessionCommandOptions session;
  CalibrateCommandOptions calibrate;
  StatusCommandOptions status;
  LiveCommandOptions live;
  CorrespondCommandOptions correspond;
};

// Adds every subcommand to `app` (which requires exactly one), writing into
// `options`, which must outlive `app`.
void AddCommands(CLI::App& app, CommandLineOptions* options);

// Parses argv into the options AddCommands registered. Throws CLI11's
// ParseError (CallForHelp for --help) or InputError naming an unknown
// subcommand or an unknown option before it (CLI11 would say only "A
// subcommand is required"). Runs nothing.
void ParseCommandLine(CLI::App& app, int argc, const char* const* argv);

}  // namespace scanimate::app
