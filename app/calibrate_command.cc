// scanimate calibrate: converts calibration files, fits one camera's
// intrinsics from board images, or calibrates a recorded board session.
// Its options: calibrate_options.cc; the work: calibration/.
#include <algorithm>
#include <cstdio>
#include <optional>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/calibration/board.h"
#include "scanimate/calibration/formats.h"
#include "scanimate/calibration/intrinsics.h"
#include "scanimate/calibration/report.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/session.h"

namespace scanimate::app {
namespace {

namespace fs = std::filesystem;
using namespace scanimate::calibration;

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

}  // namespace

int RunCalibrate(const CalibrateCommandOptions& o) {
  switch (o.action) {
    case CalibrateAction::kConvert:
      return Convert(o);
    case CalibrateAction::kIntrinsics:
      return Intrinsics(o);
    case CalibrateAction::kRig:
      return Rig(o);
  }
  return kExitFailure;
}

}  // namespace scanimate::app
