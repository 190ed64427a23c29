// calibration.yaml (docs/calibration.md): OpenCV FileStorage YAML, written
// as plain text and read with yaml-cpp through core's ConfigNode. OpenCV's
// own FileStorage parser is not used: it loops forever on some malformed
// files (tests/fuzz/corpus/calibration), while OpenCV tools still read what
// is written here (tested with cv::FileStorage).
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <limits>
#include <locale>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include <Eigen/Dense>

#include "file_util.h"
#include "scanimate/core/camera.h"
#include "scanimate/core/config.h"
#include "scanimate/core/error.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;

constexpr int kFormatVersion = 1;
// A rig's file is a few KB; more is not a calibration file, and is refused
// before it is read into memory.
constexpr std::size_t kMaxFileBytes = 16 << 20;
constexpr long long kMaxCameras = 4096;
constexpr long long kMaxImageSide = 65536;

[[noreturn]] void Fail(const fs::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

// Empty when the camera is usable; otherwise "KEY: problem" with the key of
// the calibration file at fault.
std::string CameraProblem(const Camera& camera) {
  if (camera.name.empty()) return "name: empty";
  for (const char c : camera.name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "name: holds a control character";
  }
  const CameraIntrinsics& in = camera.intrinsics;
  if (in.width <= 0 || in.height <= 0 || in.width > kMaxImageSide || in.height > kMaxImageSide) {
    return "image_width/image_height: must be in 1.." + std::to_string(kMaxImageSide) + ", got " +
           std::to_string(in.width) + "x" + std::to_string(in.height);
  }
  if (!(std::isfinite(in.fx) && std::isfinite(in.fy) && in.fx > 0 && in.fy > 0)) {
    return "K: focal lengths must be positive and finite";
  }
  if (!(std::isfinite(in.cx) && std::isfinite(in.cy))) return "K: principal point not finite";
  for (double d : in.distortion) {
    if (!std::isfinite(d)) return "distortion: not finite";
  }
  const Eigen::Matrix3d& R = camera.rotation_cam_from_world;
  if (!R.allFinite()) return "R: not finite";
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0) {
    return "R: not a rotation (R R^T != I or det R < 0)";
  }
  if (!camera.translation_cam_from_world.allFinite()) return "t: not finite";
  return "";
}

// ------------------------------------------------------------------ writing

// A double as OpenCV writes one: "1." for a whole number, else 17
// significant digits ("5.5425625842204077e+01"), so write -> read is exact.
// std::to_chars: the C locale whatever the process's LC_NUMERIC.
std::string FormatDouble(double value) {
  value += 0.0;  // -0 as 0, as OpenCV writes it
  std::array<char, 40> buffer{};
  const bool whole = value == std::trunc(value) && std::abs(value) < 1e15;
  const auto [end, ec] = whole ? std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                                               std::chars_format::fixed, 0)
                               : std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                                               std::chars_format::scientific, 16);
  if (ec != std::errc()) throw std::logic_error("FormatDouble: buffer too small");
  return std::string(buffer.data(), end) + (whole ? "." : "");
}

// A camera name as a YAML scalar both yaml-cpp and OpenCV read back as the
// same string: plain when it is a simple word, else double-quoted.
std::string FormatName(const std::string& name) {
  bool plain =
      !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
  for (const char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) {
      plain = false;
    }
  }
  // Words YAML reads as something other than a string.
  static const std::set<std::string> kSpecial = {
      "null", "Null", "NULL", "true", "True", "TRUE", "false", "False", "FALSE",
      "yes",  "Yes",  "YES",  "no",   "No",   "NO",   "on",    "On",    "ON",
      "off",  "Off",  "OFF",  "y",    "Y",    "n",    "N"};
  if (plain && !kSpecial.count(name)) return name;
  std::string quoted = "\"";
  for (const char c : name) {
    if (c == '"' || c == '\\') quoted += '\\';
    quoted += c;
  }
  return quoted + "\"";
}

// A camera's !!opencv-matrix entry: a vector on one line, a matrix one row
// per line.
void WriteMatrix(std::ostringstream& out, const std::string& key, const Eigen::MatrixXd& m) {
  out << "      " << key << ": !!opencv-matrix\n"
      << "         rows: " << m.rows() << "\n"
      << "         cols: " << m.cols() << "\n"
      << "         dt: d\n"
      << "         data: [ ";
  const bool one_line = m.rows() == 1 || m.cols() == 1;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (r > 0 && c == 0) out << (one_line ? ", " : ",\n             ");
      out << (c > 0 ? ", " : "") << FormatDouble(m(r, c));
    }
  }
  out << " ]\n";
}

// ------------------------------------------------------------------ reading

// The file's text, with OpenCV's "%YAML:1.0" first line (a directive YAML
// 1.2 parsers refuse) blanked, keeping the line numbers.
std::string ReadText(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) Fail(file, "no such file");
  if (fs::is_directory(file, ec)) Fail(file, "is a directory, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) Fail(file, "cannot open for reading");
  // At most one byte past the limit is read, also from a device that never
  // ends (/dev/zero).
  std::string text;
  std::array<char, 1 << 16> chunk{};
  while (text.size() <= kMaxFileBytes && in.read(chunk.data(), chunk.size()).gcount() > 0) {
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (text.size() > kMaxFileBytes) {
    Fail(file,
         "too large for a calibration file (over " + std::to_string(kMaxFileBytes >> 20) + " MiB)");
  }
  if (text.find('\0') != std::string::npos) Fail(file, "holds NUL bytes: not a YAML file");
  const std::size_t first_end = std::min(text.find('\n'), text.size());
  std::string first_line = text.substr(0, first_end);
  if (!first_line.empty() && first_line.back() == '\r') first_line.pop_back();
  if (first_line.starts_with('%')) {
    if (first_line != "%YAML:1.0" && first_line != "%YAML 1.0") {
      Fail(file, "line 1: expected the directive '%YAML:1.0' alone on its line");
    }
    text.replace(0, first_end, first_end, ' ');
  }
  return text;
}

// The OpenCV element types ("dt") of one channel.
bool IsSingleChannelType(const std::string& dt) {
  return dt.size() == 1 && std::string_view("ucwsifd").find(dt[0]) != std::string_view::npos;
}

// An !!opencv-matrix of `rows` x `cols` (a vector also as its transpose),
// checked against its declared size before its data is read.
Eigen::MatrixXd ReadMatrix(const ConfigNode& camera, const std::string& key, int rows, int cols) {
  const ConfigNode node = camera.Required(key);
  const std::string expected = "expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                               " !!opencv-matrix (rows, cols, dt, data)";
  if (!node.IsMap()) node.Fail(expected);
  node.CheckKeys({"rows", "cols", "dt", "data"});
  const long long declared_rows = node.Required("rows").AsInteger(1, 1 << 20);
  const long long declared_cols = node.Required("cols").AsInteger(1, 1 << 20);
  const bool is_vector = rows == 1 || cols == 1;
  if (!(declared_rows == rows && declared_cols == cols) &&
      !(is_vector && declared_rows == cols && declared_cols == rows)) {
    node.Fail(expected + ", got " + std::to_string(declared_rows) + "x" +
              std::to_string(declared_cols));
  }
  const std::string dt = node.Required("dt").AsString();
  if (!IsSingleChannelType(dt)) {
    node["dt"].Fail("'" + dt + "' is not a one-channel OpenCV type (u, c, w, s, i, f or d)");
  }
  const ConfigNode data = node.Required("data");
  if (!data.IsSequence())
    data.Fail("expected a list of " + std::to_string(rows * cols) + " numbers");
  if (data.size() != static_cast<std::size_t>(rows) * cols) {
    data.Fail("holds " + std::to_string(data.size()) + " numbers, but rows x cols is " +
              std::to_string(rows * cols));
  }
  const double limit = std::numeric_limits<double>::max();
  Eigen::MatrixXd out(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      out(r, c) = data[static_cast<std::size_t>(r) * cols + c].AsNumber(-limit, limit);
    }
  }
  return out;
}

Camera ReadCamera(const ConfigNode& node) {
  if (!node.IsMap()) node.Fail("expected a map (name, image_width, image_height, K, ...)");
  Camera camera;
  camera.name = node.Required("name").AsString();
  CameraIntrinsics& in = camera.intrinsics;
  in.width = static_cast<int>(node.Required("image_width").AsInteger(1, kMaxImageSide));
  in.height = static_cast<int>(node.Required("image_height").AsInteger(1, kMaxImageSide));
  const Eigen::MatrixXd K = ReadMatrix(node, "K", 3, 3);
  if (K(0, 1) != 0 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
    node["K"].Fail("expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  }
  in.fx = K(0, 0);
  in.fy = K(1, 1);
  in.cx = K(0, 2);
  in.cy = K(1, 2);
  const Eigen::MatrixXd distortion = ReadMatrix(node, "distortion", 1, 5);
  for (int k = 0; k < 5; ++k) in.distortion[k] = distortion(k);
  camera.rotation_cam_from_world = ReadMatrix(node, "R", 3, 3);
  camera.translation_cam_from_world = ReadMatrix(node, "t", 3, 1);
  const std::string problem = CameraProblem(camera);
  if (!problem.empty()) {
    // "KEY: what": the line of that key when it is a single key.
    const std::string key = problem.substr(0, problem.find(':'));
    const ConfigNode at = node.Has(key) ? node[key] : node;
    throw InputError(at.file().string() + ":" + std::to_string(at.line()) + ": " + node.path() +
                     "." + problem);
  }
  return camera;
}

}  // namespace

void WriteCalibration(const fs::path& file, const Calibration& calibration) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < calibration.cameras.size(); ++i) {
    const Camera& camera = calibration.cameras[i];
    const std::string problem = CameraProblem(camera);
    if (!problem.empty()) {
      throw std::invalid_argument("WriteCalibration: camera " + std::to_string(i) + " " + problem);
    }
    if (!names.insert(camera.name).second) {
      throw std::invalid_argument("WriteCalibration: duplicate camera name " + camera.name);
    }
  }
  // The layout OpenCV's FileStorage writes (3-space indents, "-" alone on
  // the line before each camera's map), so the file looks as it always did.
  std::ostringstream out;
  out.imbue(std::locale::classic());  // integers without a locale's separators
  out << "%YAML:1.0\n---\n";
  out << "version: " << kFormatVersion << "\n";
  out << "camera_count: " << calibration.cameras.size() << "\n";
  if (calibration.cameras.empty()) {
    out << "camera_names: []\ncameras: []\n";
  } else {
    out << "camera_names:\n";
    for (const Camera& camera : calibration.cameras)
      out << "   - " << FormatName(camera.name) << "\n";
    out << "cameras:\n";
    for (const Camera& camera : calibration.cameras) {
      const CameraIntrinsics& in = camera.intrinsics;
      Eigen::Matrix3d K;
      K << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1;
      Eigen::Matrix<double, 1, 5> distortion;
      for (int k = 0; k < 5; ++k) distortion(k) = in.distortion[k];
      out << "   -\n";
      out << "      name: " << FormatName(camera.name) << "\n";
      out << "      image_width: " << in.width << "\n";
      out << "      image_height: " << in.height << "\n";
      WriteMatrix(out, "K", K);
      WriteMatrix(out, "distortion", distortion);
      WriteMatrix(out, "R", camera.rotation_cam_from_world);
      WriteMatrix(out, "t", camera.translation_cam_from_world);
    }
  }
  internal::WriteFileAtomically(file, out.str());
}

Calibration ReadCalibration(const fs::path& file) {
  const ConfigNode root = ParseConfig(ReadText(file), file);
  if (!root.IsMap()) {
    root.Fail("not a calibration file: expected a map with camera_count, camera_names, cameras");
  }
  // Other keys are allowed: tools that write this format may add their own.
  if (root.Has("version") && root["version"].AsInteger(0, 1 << 30) != kFormatVersion) {
    root["version"].Fail("unsupported (this build reads version " + std::to_string(kFormatVersion) +
                         ")");
  }
  const ConfigNode count_node = root.Required("camera_count");
  const long long count = count_node.AsInteger(0, kMaxCameras);
  const ConfigNode cameras = root.Required("cameras");
  if (!cameras.IsSequence()) cameras.Fail("expected a list of cameras");
  if (cameras.size() != static_cast<std::size_t>(count)) {
    cameras.Fail("holds " + std::to_string(cameras.size()) + " cameras but camera_count is " +
                 std::to_string(count) + " (truncated file?)");
  }
  const ConfigNode names = root.Required("camera_names");
  if (!names.IsSequence() || names.size() != static_cast<std::size_t>(count)) {
    names.Fail("expected a list of camera_count (" + std::to_string(count) + ") names");
  }
  Calibration calibration;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    Camera camera = ReadCamera(cameras[i]);
    const std::string listed = names[i].AsString();
    if (listed != camera.name) {
      cameras[i]["name"].Fail("'" + camera.name + "' but camera_names[" + std::to_string(i) +
                              "] is '" + listed + "'");
    }
    if (!seen.insert(camera.name).second) {
      cameras[i]["name"].Fail("duplicate camera name '" + camera.name + "'");
    }
    calibration.cameras.push_back(std::move(camera));
  }
  return calibration;
}

}  // namespace scanimate
