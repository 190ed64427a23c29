// scanimate calibrate: converts calibration files, fits one camera's
// intrinsics from board images, or calibrates a recorded board session.
// Its options: calibrate_options.cc; the work: calibration/.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <thread>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/calibration/board.h"
#include "scanimate/calibration/check.h"
#include "scanimate/calibration/formats.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/calibration/live.h"
#include "scanimate/calibration/report.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/session.h"
#include "scanimate/net/daemon_sockets.h"
#include "scanimate/net/secure_socket.h"
#include "scanimate/net/wire_socket.h"

namespace scanimate::app {
namespace {

namespace fs = std::filesystem;
using namespace scanimate::calibration;

// Set by SIGTERM/SIGINT during `calibrate live` (a handler may only set a flag).
volatile sig_atomic_t calibrate_stop_signal = 0;
void RequestCalibrateStop(int signal_number) { calibrate_stop_signal = signal_number; }

std::pair<int, int> ParseSize(const std::string& text, const char* option) {
  int a = 0, b = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X') ||
      a < 2 || b < 2 || a > 64 || b > 64) {
    throw InputError(std::string(option) + ": '" + text +
                     "' is not COLSxROWS (e.g. 4x7, each 2..64)");
  }
  return {a, b};
}

BoardSpec BoardFrom(const CalibrateCommandOptions& o, const fs::path& session) {
  const int given = (o.board_json.empty() ? 0 : 1) + (o.checkerboard.empty() ? 0 : 1) +
                    (o.charuco.empty() ? 0 : 1);
  if (given > 1) throw InputError("--board-json, --checkerboard and --charuco: give one");
  BoardSpec board;
  if (!o.checkerboard.empty() || !o.charuco.empty()) {
    if (o.square_mm <= 0) throw InputError("--square-mm: needed with --checkerboard or --charuco");
    if (!o.checkerboard.empty()) {
      const auto [x, y] = ParseSize(o.checkerboard, "--checkerboard");
      board = MakeCheckerboardSpec(x, y, o.square_mm / 1000);
    } else {
      const auto [x, y] = ParseSize(o.charuco, "--charuco");
      if (o.marker_mm <= 0) throw InputError("--marker-mm: needed with --charuco");
      board = MakeCharucoSpec(x, y, o.square_mm / 1000, o.marker_mm / 1000, o.dictionary);
    }
    std::string why;
    if (!board.IsValid(&why)) throw InputError(why);
    return board;
  }
  fs::path json = o.board_json;
  if (json.empty() && !session.empty()) json = session / "groundtruth" / "board.json";
  if (json.empty()) throw InputError("the board: give --checkerboard, --charuco or --board-json");
  if (!fs::exists(json)) {
    throw InputError(json.string() +
                     ": no board description (give --checkerboard, --charuco or --board-json)");
  }
  return ReadBoardJson(json);
}

int Convert(const CalibrateCommandOptions& o) {
  const CalibrationFormat from =
      o.from.empty() ? DetectFormat(o.input) : ParseFormatName(o.from, "--from");
  const CalibrationFormat to =
      o.to.empty() ? DetectFormat(o.output, true) : ParseFormatName(o.to, "--to");
  FormatOptions read, write;
  if (!o.world_up.empty()) {
    const WorldUp up = o.world_up == "y"   ? WorldUp::kY
                       : o.world_up == "z" ? WorldUp::kZ
                                           : WorldUp::kKeep;
    (from == CalibrationFormat::kScanimate ? write : read).world_up = up;
  }
  const Calibration calibration = ImportCalibration(o.input, from, read);
  ExportCalibration(o.output, calibration, to, write);
  spdlog::info("calibrate: {} cameras from {} ({}) to {} ({})", calibration.cameras.size(),
               o.input.string(), FormatName(from), o.output.string(), FormatName(to));
  return kExitOk;
}

std::vector<fs::path> ImageFiles(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> files;
  for (const fs::path& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      std::vector<fs::path> found;
      for (const fs::directory_entry& entry : fs::directory_iterator(input)) {
        std::string extension = entry.path().extension().string();
        std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
        if (extension == ".png" || extension == ".jpg" || extension == ".jpeg" ||
            extension == ".bmp" || extension == ".tif" || extension == ".tiff") {
          found.push_back(entry.path());
        }
      }
      std::sort(found.begin(), found.end());
      if (found.empty())
        throw InputError(input.string() + ": holds no images (png, jpg, bmp, tif)");
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(input, ec)) {
      files.push_back(input);
    } else {
      throw InputError(input.string() + ": no such file or folder");
    }
  }
  return files;
}

int Intrinsics(const CalibrateCommandOptions& o) {
  const BoardSpec board = BoardFrom(o, {});
  DetectionOptions detection;
  detection.max_edge_width_px = o.max_edge_width_px;
  if (o.detect_side_px > 0) detection.max_detection_side_px = o.detect_side_px;
  detection.refuse_ambiguous = false;  // one camera's intrinsics do not need the corner order
  std::vector<BoardView> views;
  cv::Size size;
  for (const fs::path& file : ImageFiles(o.images)) {
    std::string why;
    const cv::Mat image = ReadImageFile(file, ImageColour::kGrey, &why);
    if (image.empty()) throw InputError(file.string() + ": not a PNG or JPEG image (" + why + ")");
    if (size.area() == 0) size = image.size();
    if (image.size() != size) {
      throw InputError(file.string() + ": " + std::to_string(image.cols) + "x" +
                       std::to_string(image.rows) + ", but the first image is " +
                       std::to_string(size.width) + "x" + std::to_string(size.height));
    }
    BoardView view;
    view.label = file.filename().string();
    view.detection = DetectBoard(image, board, detection);
    spdlog::info("calibrate: {}: {}", view.label,
                 view.detection.accepted ? std::to_string(view.detection.pixels.size()) + " corners"
                                         : view.detection.reason);
    views.push_back(std::move(view));
  }
  const IntrinsicsResult result = CalibrateIntrinsics(o.camera, size, views, board);
  for (const ViewError& view : result.views) {
    if (view.used) {
      spdlog::info("calibrate: {}: {:.3f} px mean, {:.3f} px p95", view.label, view.mean_px,
                   view.p95_px);
    } else {
      spdlog::warn("calibrate: {}: not used: {}", view.label, view.reason);
    }
  }
  const CameraIntrinsics& in = result.intrinsics;
  spdlog::info(
      "calibrate: {}: fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} k1 {:.4f} k2 {:.4f} p1 {:.5f} p2 "
      "{:.5f} "
      "k3 {:.4f}; rms {:.3f} px over {} views; coverage {}/{} cells{}",
      o.camera, in.fx, in.fy, in.cx, in.cy, in.distortion[0], in.distortion[1], in.distortion[2],
      in.distortion[3], in.distortion[4], result.rms_px, result.used.size(), result.covered_cells,
      result.coverage_cells,
      result.empty_regions.empty() ? "" : " (no corners: " + result.empty_regions + ")");
  Calibration calibration;
  Camera camera;
  camera.name = o.camera;
  camera.intrinsics = in;
  calibration.cameras.push_back(camera);
  WriteCalibration(o.output, calibration);
  if (!o.report.empty()) {
    fs::create_directories(o.report);
    WriteCoveragePng(o.report / ("coverage_" + o.camera + ".png"), size, views, result);
  }
  return kExitOk;
}

int Rig(const CalibrateCommandOptions& o) {
  const BoardSpec board = BoardFrom(o, o.input);
  SessionCalibrationOptions options;
  options.detection.max_edge_width_px = o.max_edge_width_px;
  if (o.detect_side_px > 0) options.detection.max_detection_side_px = o.detect_side_px;
  options.frame_step = o.step;
  options.rig.refine_intrinsics = o.refine_intrinsics;
  if (o.floor_frame >= 0) options.rig.floor_frame = o.floor_frame;
  std::size_t frames = 0;
  {
    const SessionReader reader(o.input);
    for (int c = 0; c < reader.num_cameras(); ++c)
      frames += (reader.frames(c).size() + o.step - 1) / o.step;
  }
  std::optional<Progress> progress;
  if (!o.quiet) progress.emplace("board detection", frames);
  const SessionCalibration result =
      CalibrateSession(o.input, board, options, progress ? &*progress : nullptr);
  if (progress) progress->Done();
  const fs::path out = o.output.empty() ? o.input / "calibration.yaml" : o.output;
  WriteCalibration(out, result.rig.calibration);
  const fs::path report = o.report.empty() ? o.input / "calibration_report" : o.report;
  WriteReport(report, result);
  for (const std::string& line : ReportLines(result)) spdlog::info("calibrate: {}", line);
  spdlog::info("calibrate: {} written; report in {}", out.string(), report.string());
  return kExitOk;
}

int Check(const CalibrateCommandOptions& o) {
  const BoardSpec board = BoardFrom(o, o.input);
  const fs::path stored_file = o.calibration.empty() ? o.input / "calibration.yaml" : o.calibration;
  if (!fs::exists(stored_file)) {
    throw InputError(stored_file.string() +
                     ": no calibration to check (give --calibration, or calibrate the rig first)");
  }
  const Calibration stored = ReadCalibration(stored_file);
  const SessionReader reader(o.input);
  if (static_cast<std::size_t>(reader.num_cameras()) != stored.cameras.size()) {
    throw InputError(stored_file.string() + ": " + std::to_string(stored.cameras.size()) +
                     " cameras, but the session " + o.input.string() + " has " +
                     std::to_string(reader.num_cameras()));
  }
  SessionCalibrationOptions options;
  options.detection.max_edge_width_px = o.max_edge_width_px;
  if (o.detect_side_px > 0) options.detection.max_detection_side_px = o.detect_side_px;
  options.frame_step = o.step;
  std::size_t frames = 0;
  for (int c = 0; c < reader.num_cameras(); ++c)
    frames += (reader.frames(c).size() + o.step - 1) / o.step;
  std::optional<Progress> progress;
  if (!o.quiet) progress.emplace("board detection", frames);
  const std::vector<std::vector<BoardView>> views =
      DetectSessionBoards(reader, board, options, progress ? &*progress : nullptr);
  if (progress) progress->Done();
  CheckOptions check;
  check.moved_px = o.moved_px;
  DriftCheck drift(stored, board, check);
  // Instant by instant, as a rig delivers them.
  std::map<std::int64_t, std::vector<std::pair<int, const BoardView*>>> by_frame;
  for (int c = 0; c < reader.num_cameras(); ++c) {
    for (const BoardView& view : views[static_cast<std::size_t>(c)])
      by_frame[view.frame_index].emplace_back(c, &view);
  }
  for (const auto& [frame, seen] : by_frame) {
    for (const auto& [c, view] : seen) drift.Add(c, frame, *view);
  }
  int moved = 0, unknown = 0;
  const std::vector<CameraDrift> drifts = drift.Result();
  if (!o.report.empty()) {
    fs::create_directories(o.report);
    std::ofstream text(o.report / "check.txt");
    for (const CameraDrift& camera : drifts) text << camera.verdict << "\n";
    if (!text) throw InputError((o.report / "check.txt").string() + ": cannot be written");
  }
  for (const CameraDrift& camera : drifts) {
    if (camera.moved) {
      ++moved;
      spdlog::warn("calibrate check: {}", camera.verdict);
    } else {
      unknown += camera.views < check.min_views ? 1 : 0;
      spdlog::info("calibrate check: {}", camera.verdict);
    }
  }
  if (unknown == static_cast<int>(stored.cameras.size())) {
    throw InputError(o.input.string() +
                     ": no camera saw the board together with another, so nothing was checked "
                     "(wave the board where neighbouring cameras both see it)");
  }
  if (moved > 0) {
    spdlog::error(
        "calibrate check: {} of {} cameras moved since {} was made: calibrate the rig again "
        "(scanimate calibrate rig)",
        moved, stored.cameras.size(), stored_file.string());
    return kExitBadInput;
  }
  spdlog::info("calibrate check: {} holds for {} of {} cameras{}", stored_file.string(),
               stored.cameras.size() - unknown, stored.cameras.size(),
               unknown > 0 ? " (the others shared too few views)" : "");
  return kExitOk;
}

std::string LiveLine(const LiveCameraState& camera) {
  char text[400];
  std::string fit = "intrinsics: need 4 views";
  if (camera.rms_px >= 0) {
    char f[120];
    std::snprintf(f, sizeof f, "rms %.2f px, coverage %d/%d", camera.rms_px, camera.covered_cells,
                  camera.coverage_cells);
    fit = f;
  }
  std::string drift;
  if (camera.drift) drift = "; drift: " + camera.drift->verdict.substr(camera.camera.size() + 2);
  std::snprintf(text, sizeof text,
                "%s: %lld previews, board in %lld of %lld looked at, %d views; %s",
                camera.camera.c_str(), static_cast<long long>(camera.previews),
                static_cast<long long>(camera.accepted), static_cast<long long>(camera.looked),
                camera.views, fit.c_str());
  std::string line = text + drift;
  if (!camera.empty_regions.empty() && camera.rms_px >= 0)
    line += "; no corners yet: " + camera.empty_regions;
  if (!camera.last_refusal.empty() && camera.accepted == 0) line += "; " + camera.last_refusal;
  return line;
}

int Live(const CalibrateCommandOptions& o) {
  const BoardSpec board = BoardFrom(o, {});
  std::optional<Calibration> stored;
  if (!o.calibration.empty()) stored = ReadCalibration(o.calibration);
  LiveOptions options;
  options.detection.max_edge_width_px = o.max_edge_width_px;
  if (o.detect_side_px > 0) options.detection.max_detection_side_px = o.detect_side_px;
  options.check.moved_px = o.moved_px;
  LiveCalibration live(board, stored, options);
  net::SecurityOptions security;
  security.secret_key_file = o.client_key;
  security.server_public_key_file = o.server_key;
  zmq::context_t context;
  std::vector<zmq::socket_t> sockets;
  for (const std::string& endpoint : o.connect) {
    std::string why;
    if (!net::IsValidEndpoint(endpoint, false, &why)) throw InputError("--connect: " + why);
    zmq::socket_t& socket = sockets.emplace_back(context, zmq::socket_type::sub);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::rcvhwm, 200);
    if (endpoint.find("://[") != std::string::npos) socket.set(zmq::sockopt::ipv6, 1);
    net::ApplySecurity(socket, net::SocketRole::kClient, endpoint, security);
    socket.set(zmq::sockopt::subscribe, "sil");
    socket.connect(endpoint);
  }
  struct sigaction action {};
  action.sa_handler = RequestCalibrateStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  Clock::time_point next_update = start + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(o.interval_s));
  std::vector<zmq::pollitem_t> items;
  for (zmq::socket_t& socket : sockets) items.push_back({socket.handle(), 0, ZMQ_POLLIN, 0});
  std::int64_t without_preview = 0, undecodable = 0;
  spdlog::info(
      "calibrate live: listening to {} acquire daemons; wave the board before every camera",
      sockets.size());
  auto print = [&] {
    for (const LiveCameraState& camera : live.Update())
      std::printf("calibrate live: %s\n", LiveLine(camera).c_str());
    std::fflush(stdout);
  };
  while (calibrate_stop_signal == 0) {
    const Clock::time_point now = Clock::now();
    if (o.seconds > 0 && now - start >= std::chrono::duration<double>(o.seconds)) break;
    if (now >= next_update) {
      print();
      next_update = now + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(o.interval_s));
    }
    zmq::poll(items, std::chrono::milliseconds(50));
    for (std::size_t s = 0; s < sockets.size(); ++s) {
      for (int received = 0; received < 64; ++received) {
        net::WireMessage message;
        if (!net::ReceiveMessage(sockets[s], &message, zmq::recv_flags::dontwait)) break;
        net::DecodeError error;
        const std::optional<net::SilhouetteMessage> sil =
            net::DecodeSilhouette(net::View(message), &error);
        if (!sil) {
          if (undecodable++ == 0)
            spdlog::warn("calibrate live: a message from {} did not decode: {}", o.connect[s],
                         error.message);
          continue;
        }
        const cv::Mat preview = net::DecodePreview(*sil);
        if (preview.empty()) {
          if (without_preview++ == 0)
            spdlog::warn(
                "calibrate live: camera {} sends no preview: set preview.max_side (e.g. 640) in "
                "its acquire daemon's config",
                sil->camera);
          continue;
        }
        live.AddPreview(sil->camera, sil->stamp.frame_index, preview, sil->mask.size());
      }
    }
  }
  if (calibrate_stop_signal != 0)
    spdlog::info("calibrate live: signal {}: stopping", static_cast<int>(calibrate_stop_signal));
  print();
  if (!o.report.empty()) {
    fs::create_directories(o.report);
    live.WriteCoverage(o.report);
    spdlog::info("calibrate live: coverage PNGs in {}", o.report.string());
  }
  return kExitOk;
}

}  // namespace

int RunCalibrate(const CalibrateCommandOptions& o) {
  switch (o.action) {
    case CalibrateAction::kConvert:
      return Convert(o);
    case CalibrateAction::kIntrinsics:
      return Intrinsics(o);
    case CalibrateAction::kRig:
      return Rig(o);
    case CalibrateAction::kCheck:
      return Check(o);
    case CalibrateAction::kLive:
      return Live(o);
  }
  return kExitFailure;
}

}  // namespace scanimate::app
