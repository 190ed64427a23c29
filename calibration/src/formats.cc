#include "scanimate/calibration/formats.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <utility>

#include <spdlog/spdlog.h>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "file_text.h"
#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "toml_reader.h"
#include "xml_reader.h"

namespace fs = std::filesystem;

namespace scanimate::calibration {
namespace internal {

std::string ReadFileText(const fs::path& file) {
  constexpr std::size_t kMaxBytes = std::size_t{16} << 20;
  std::error_code ec;
  if (!fs::exists(file, ec)) throw InputError(file.string() + ": no such file");
  if (fs::is_directory(file, ec)) throw InputError(file.string() + ": is a folder, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open for reading: " + std::strerror(errno));
  std::string text;
  std::array<char, 1 << 16> chunk{};
  while (text.size() <= kMaxBytes && in.read(chunk.data(), chunk.size()).gcount() > 0) {
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (text.size() > kMaxBytes) throw InputError(file.string() + ": too large (over 16 MiB)");
  return text;
}

void WriteFileAtomically(const fs::path& file, const std::string& text) {
  const fs::path temporary = file.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(file.string() + ": cannot write: " + std::strerror(errno));
    }
    out << text;
    out.flush();
    if (!out) throw InputError(file.string() + ": write failed: " + std::strerror(errno));
  }
  std::error_code ec;
  fs::rename(temporary, file, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw InputError(file.string() + ": cannot rename into place: " + ec.message());
  }
}

std::string FormatDouble(double value) {
  std::array<char, 40> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%.17g", value);
  std::string text = buffer.data();
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

}  // namespace internal

namespace {

using internal::FormatDouble;
using internal::TomlTable;
using internal::TomlValue;
using internal::XmlElement;

constexpr int kMaxImageSide = 65536;

[[noreturn]] void FailAt(const std::string& file, int line, const std::string& what) {
  throw InputError(file + ":" + std::to_string(line) + ": " + what);
}

// A rotation matrix read from a file: orthonormal to 1e-4 (files print few
// digits), made exactly orthonormal; refused otherwise.
Eigen::Matrix3d CheckedRotation(const Eigen::Matrix3d& m, const std::string& file, int line,
                                const std::string& what) {
  if (!m.allFinite()) FailAt(file, line, what + ": not finite");
  if ((m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
      m.determinant() < 0) {
    FailAt(file, line, what + ": not a rotation (R R^T != I or det R < 0)");
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

Eigen::Matrix3d FromRodrigues(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

Eigen::Vector3d ToRodrigues(const Eigen::Matrix3d& m) {
  const Eigen::AngleAxisd aa(m);
  return aa.axis() * aa.angle();
}

void CheckIntrinsics(const CameraIntrinsics& in, const std::string& file, int line,
                     const std::string& camera) {
  auto fail = [&](const std::string& what) {
    FailAt(file, line, "camera '" + camera + "': " + what);
  };
  if (in.width < 1 || in.width > kMaxImageSide || in.height < 1 || in.height > kMaxImageSide) {
    fail("image size " + std::to_string(in.width) + "x" + std::to_string(in.height) +
         " is not in 1..65536");
  }
  if (!(std::isfinite(in.fx) && std::isfinite(in.fy) && in.fx > 0 && in.fy > 0)) {
    fail("focal lengths must be positive and finite");
  }
  if (!std::isfinite(in.cx) || !std::isfinite(in.cy)) fail("principal point not finite");
  for (double d : in.distortion) {
    if (!std::isfinite(d)) fail("distortion not finite");
  }
}

int ImageSide(double value, const std::string& file, int line, const std::string& what) {
  if (!(value >= 1 && value <= kMaxImageSide) || value != std::floor(value)) {
    FailAt(file, line,
           what + ": " + FormatDouble(value) + " is not a whole number of pixels in 1..65536");
  }
  return static_cast<int>(value);
}

// Foreign camera (lengths in file units, foreign world) -> ours.
struct WorldChange {
  Eigen::Matrix3d ours_from_foreign = Eigen::Matrix3d::Identity();
  double unit_m = 1.0;
};

WorldChange ChangeFor(CalibrationFormat format, const FormatOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  WorldChange change;
  change.ours_from_foreign =
      OursFromForeignWorld(options.world_up.value_or(DefaultWorldUp(format)));
  change.unit_m = options.length_unit_m.value_or(DefaultLengthUnit(format));
  return change;
}

// x_cam = R_f x_f + t_f (file units); x_f = A^T x_ours / unit.
void SetExtrinsicsFromForeign(Camera* camera, const Eigen::Matrix3d& r_foreign,
                              const Eigen::Vector3d& t_foreign, const WorldChange& change) {
  camera->rotation_cam_from_world = r_foreign * change.ours_from_foreign.transpose();
  camera->translation_cam_from_world = t_foreign * change.unit_m;
}
Eigen::Matrix3d ForeignRotation(const Camera& camera, const WorldChange& change) {
  return camera.rotation_cam_from_world * change.ours_from_foreign;
}
Eigen::Vector3d ForeignTranslation(const Camera& camera, const WorldChange& change) {
  return camera.translation_cam_from_world / change.unit_m;
}

void CheckUniqueNames(const Calibration& calibration, const std::string& file) {
  std::set<std::string> seen;
  for (const Camera& camera : calibration.cameras) {
    if (camera.name.empty()) throw InputError(file + ": a camera has no name");
    if (!seen.insert(camera.name).second) {
      throw InputError(file + ": camera name '" + camera.name + "' appears twice");
    }
  }
  if (calibration.cameras.empty()) throw InputError(file + ": holds no cameras");
}

// ------------------------------------------------------------------ TOML

const TomlValue& RequiredKey(const TomlTable& table, const std::string& key,
                             const std::string& file) {
  const TomlValue* value = table.Find(key);
  if (!value) FailAt(file, table.line, "[" + table.name + "]." + key + ": missing");
  return *value;
}

double TomlNumber(const TomlValue& value, const std::string& file, const std::string& what) {
  if (value.kind != TomlValue::Kind::kNumber)
    FailAt(file, value.line, what + ": expected a number");
  return value.number;
}

std::vector<double> TomlNumbers(const TomlValue& value, std::size_t min_count,
                                std::size_t max_count, const std::string& file,
                                const std::string& what) {
  if (value.kind != TomlValue::Kind::kArray) FailAt(file, value.line, what + ": expected an array");
  if (value.items.size() < min_count || value.items.size() > max_count) {
    const std::string expected =
        min_count == max_count ? std::to_string(min_count)
                               : std::to_string(min_count) + " to " + std::to_string(max_count);
    FailAt(
        file, value.line,
        what + ": holds " + std::to_string(value.items.size()) + " values, expected " + expected);
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < value.items.size(); ++i) {
    out.push_back(TomlNumber(value.items[i], file, what + "[" + std::to_string(i) + "]"));
  }
  return out;
}

Calibration ReadToml(const fs::path& path, CalibrationFormat format, const WorldChange& change) {
  const std::string file = path.string();
  const internal::TomlDocument document = internal::ParseToml(internal::ReadFileText(path), file);
  Calibration calibration;
  for (const TomlTable& table : document.tables) {
    if (table.name.empty()) {
      if (!table.entries.empty()) {
        FailAt(file, table.entries.front().second.line,
               "'" + table.entries.front().first + "' outside any [camera] table");
      }
      continue;
    }
    if (table.name == "metadata") continue;
    const std::string where = "[" + table.name + "]";
    Camera camera;
    const TomlValue* name = table.Find("name");
    if (name) {
      if (name->kind != TomlValue::Kind::kString)
        FailAt(file, name->line, where + ".name: expected a string");
      camera.name = name->text;
    } else {
      camera.name = table.name;
    }
    if (const TomlValue* fisheye = table.Find("fisheye");
        fisheye && fisheye->kind == TomlValue::Kind::kBool && fisheye->boolean) {
      FailAt(file, fisheye->line,
             where + ": fisheye cameras are not supported (the model is OpenCV's k1 k2 p1 p2 k3)");
    }
    const TomlValue& size = RequiredKey(table, "size", file);
    const std::vector<double> wh = TomlNumbers(size, 2, 2, file, where + ".size");
    camera.intrinsics.width = ImageSide(wh[0], file, size.line, where + ".size[0]");
    camera.intrinsics.height = ImageSide(wh[1], file, size.line, where + ".size[1]");
    const TomlValue& matrix = RequiredKey(table, "matrix", file);
    if (matrix.kind != TomlValue::Kind::kArray || matrix.items.size() != 3) {
      FailAt(file, matrix.line, where + ".matrix: expected 3 rows of 3 numbers");
    }
    Eigen::Matrix3d K;
    for (int r = 0; r < 3; ++r) {
      const std::vector<double> row =
          TomlNumbers(matrix.items[r], 3, 3, file, where + ".matrix[" + std::to_string(r) + "]");
      for (int c = 0; c < 3; ++c) K(r, c) = row[c];
    }
    if (K(0, 1) != 0 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
      FailAt(file, matrix.line,
             where + ".matrix: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)");
    }
    camera.intrinsics.fx = K(0, 0);
    camera.intrinsics.fy = K(1, 1);
    camera.intrinsics.cx = K(0, 2);
    camera.intrinsics.cy = K(1, 2);
    const TomlValue& distortions = RequiredKey(table, "distortions", file);
    const std::vector<double> d = TomlNumbers(distortions, 4, 5, file, where + ".distortions");
    for (std::size_t k = 0; k < d.size(); ++k) camera.intrinsics.distortion[k] = d[k];
    const TomlValue& rotation = RequiredKey(table, "rotation", file);
    const std::vector<double> r = TomlNumbers(rotation, 3, 3, file, where + ".rotation");
    const TomlValue& translation = RequiredKey(table, "translation", file);
    const std::vector<double> t = TomlNumbers(translation, 3, 3, file, where + ".translation");
    CheckIntrinsics(camera.intrinsics, file, table.line, camera.name);
    SetExtrinsicsFromForeign(&camera, FromRodrigues({r[0], r[1], r[2]}), {t[0], t[1], t[2]},
                             change);
    calibration.cameras.push_back(std::move(camera));
  }
  (void)format;
  CheckUniqueNames(calibration, file);
  return calibration;
}

std::string TomlString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string TomlArray(const std::vector<double>& values) {
  std::string out = "[ ";
  for (double v : values) out += FormatDouble(v) + ", ";
  return out + "]";
}

void WriteToml(const fs::path& path, const Calibration& calibration, CalibrationFormat format,
               const WorldChange& change) {
  std::ostringstream out;
  for (std::size_t i = 0; i < calibration.cameras.size(); ++i) {
    const Camera& camera = calibration.cameras[i];
    const CameraIntrinsics& in = camera.intrinsics;
    // Pose2Sim numbers its tables from 1, Anipose and caliscope from 0.
    const std::size_t number = format == CalibrationFormat::kPose2Sim ? i + 1 : i;
    out << "[cam_" << (format == CalibrationFormat::kPose2Sim && number < 10 ? "0" : "") << number
        << "]\n";
    out << "name = " << TomlString(camera.name) << "\n";
    if (format == CalibrationFormat::kCaliscope) out << "port = " << i << "\n";
    out << "size = " << TomlArray({static_cast<double>(in.width), static_cast<double>(in.height)})
        << "\n";
    out << "matrix = [ " << TomlArray({in.fx, 0.0, in.cx}) << ", " << TomlArray({0.0, in.fy, in.cy})
        << ", [ 0.0, 0.0, 1.0, ], ]\n";
    std::vector<double> d(in.distortion.begin(), in.distortion.end());
    if (format == CalibrationFormat::kPose2Sim && d[4] == 0) d.pop_back();  // as Pose2Sim writes
    out << "distortions = " << TomlArray(d) << "\n";
    const Eigen::Vector3d r = ToRodrigues(ForeignRotation(camera, change));
    const Eigen::Vector3d t = ForeignTranslation(camera, change);
    out << "rotation = " << TomlArray({r.x(), r.y(), r.z()}) << "\n";
    out << "translation = " << TomlArray({t.x(), t.y(), t.z()}) << "\n";
    if (format == CalibrationFormat::kPose2Sim) out << "fisheye = false\n";
    out << "\n";
  }
  out << "[metadata]\nadjusted = false\nerror = 0.0\n";
  internal::WriteFileAtomically(path, out.str());
}

// ------------------------------------------------------------------ Qualisys

// Qualisys stores intrinsics in sensor units of 1/64 pixel, the camera's
// pose as its position (mm) and orientation (columns: the camera's axes in
// the world, camera y up and z backwards).
constexpr double kQualisysSubpixels = 64.0;

Eigen::Matrix3d FlipYZ() { return Eigen::Vector3d(1, -1, -1).asDiagonal(); }

double Attribute(const XmlElement& element, const std::string& key, const std::string& file) {
  const auto it = element.attributes.find(key);
  if (it == element.attributes.end()) {
    FailAt(file, element.line, "<" + element.name + ">: attribute '" + key + "' missing");
  }
  const std::string& text = it->second;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
    FailAt(file, element.line,
           "<" + element.name + "> " + key + "=\"" + text + "\" is not a finite number");
  }
  return value;
}

const XmlElement& OnlyChild(const XmlElement& parent, const std::string& name,
                            const std::string& file) {
  const std::vector<const XmlElement*> found = parent.Children(name);
  if (found.size() != 1) {
    FailAt(file, parent.line,
           "<" + parent.name + "> holds " + std::to_string(found.size()) + " <" + name +
               "> elements, expected one");
  }
  return *found.front();
}

Calibration ReadQualisys(const fs::path& path, const WorldChange& change) {
  const std::string file = path.string();
  const XmlElement root = internal::ParseXml(internal::ReadFileText(path), file);
  if (root.name != "calibration")
    FailAt(file, root.line, "expected <calibration>, got <" + root.name + ">");
  const XmlElement& cameras = OnlyChild(root, "cameras", file);
  Calibration calibration;
  for (const XmlElement* element : cameras.Children("camera")) {
    const auto serial = element->attributes.find("serial");
    if (serial == element->attributes.end())
      FailAt(file, element->line, "<camera>: attribute 'serial' missing");
    const auto model = element->attributes.find("model");
    // Like Pose2Sim: marker-only cameras (no video) are left out.
    if (model != element->attributes.end() && model->second != "none" &&
        model->second.find("Video") == std::string::npos) {
      spdlog::info("{}: camera '{}' is a marker camera (model '{}'), left out", file,
                   serial->second, model->second);
      continue;
    }
    if (element->attributes.count("video_resolution") != 0) {
      FailAt(file, element->line,
             "camera '" + serial->second +
                 "': video_resolution is set; only full-resolution video "
                 "calibrations are supported");
    }
    Camera camera;
    camera.name = serial->second;
    const XmlElement& fov = OnlyChild(*element, "fov_video", file);
    const double left = Attribute(fov, "left", file), top = Attribute(fov, "top", file);
    CameraIntrinsics& in = camera.intrinsics;
    in.width =
        ImageSide(Attribute(fov, "right", file) - left + 1, file, fov.line, "fov_video width");
    in.height =
        ImageSide(Attribute(fov, "bottom", file) - top + 1, file, fov.line, "fov_video height");
    const XmlElement& intrinsic = OnlyChild(*element, "intrinsic", file);
    in.fx = Attribute(intrinsic, "focalLengthU", file) / kQualisysSubpixels;
    in.fy = Attribute(intrinsic, "focalLengthV", file) / kQualisysSubpixels;
    in.cx = Attribute(intrinsic, "centerPointU", file) / kQualisysSubpixels - left;
    in.cy = Attribute(intrinsic, "centerPointV", file) / kQualisysSubpixels - top;
    if (intrinsic.attributes.count("skew") != 0 && Attribute(intrinsic, "skew", file) != 0) {
      FailAt(file, intrinsic.line, "camera '" + camera.name + "': non-zero skew is not supported");
    }
    // Distortion on normalised coordinates, as OpenCV's (docs/calibration.md
    // says why these are not divided by 64 as Pose2Sim's converter does).
    in.distortion = {Attribute(intrinsic, "radialDistortion1", file),
                     Attribute(intrinsic, "radialDistortion2", file),
                     Attribute(intrinsic, "tangentalDistortion1", file),
                     Attribute(intrinsic, "tangentalDistortion2", file),
                     Attribute(intrinsic, "radialDistortion3", file)};
    CheckIntrinsics(in, file, intrinsic.line, camera.name);
    const XmlElement& transform = OnlyChild(*element, "transform", file);
    Eigen::Matrix3d stored;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        stored(i, j) = Attribute(
            transform, std::string{'r', static_cast<char>('1' + i), static_cast<char>('1' + j)},
            file);
      }
    }
    // Pose2Sim's reading (calib_qca_to_toml): the rows of the stored matrix
    // are the camera's axes, so it is qcam_from_world.
    const Eigen::Matrix3d qcam_from_world =
        CheckedRotation(stored, file, transform.line, "camera '" + camera.name + "' transform");
    const Eigen::Vector3d centre(Attribute(transform, "x", file), Attribute(transform, "y", file),
                                 Attribute(transform, "z", file));
    const Eigen::Matrix3d r = FlipYZ() * qcam_from_world;
    SetExtrinsicsFromForeign(&camera, r, -r * centre, change);
    calibration.cameras.push_back(std::move(camera));
  }
  CheckUniqueNames(calibration, file);
  return calibration;
}

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

void WriteQualisys(const fs::path& path, const Calibration& calibration,
                   const WorldChange& change) {
  std::ostringstream out;
  out << "<?xml version='1.0' encoding='ASCII'?>\n"
         "<calibration created=\"scanimate\" type=\"regular\">\n"
         "  <results min-max-diff=\"0.\" std-dev=\"0.\"/>\n  <cameras>\n";
  for (const Camera& camera : calibration.cameras) {
    const CameraIntrinsics& in = camera.intrinsics;
    const std::string fov = "bottom=\"" + std::to_string(in.height - 1) + "\" left=\"0\" right=\"" +
                            std::to_string(in.width - 1) + "\" top=\"0\"";
    out << "    <camera active=\"1\" avg-residual=\"0.\" model=\"none\" serial=\""
        << XmlEscape(camera.name) << "\" viewrotation=\"0\">\n";
    for (const char* tag : {"fov_marker", "fov_marker_max", "fov_video", "fov_video_max"}) {
      out << "      <" << tag << " " << fov << "/>\n";
    }
    const Eigen::Matrix3d r = ForeignRotation(camera, change);
    const Eigen::Vector3d t = ForeignTranslation(camera, change);
    const Eigen::Matrix3d qcam_from_world = FlipYZ() * r;
    const Eigen::Vector3d centre = -r.transpose() * t;
    out << "      <transform";
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        out << " r" << i + 1 << j + 1 << "=\"" << FormatDouble(qcam_from_world(i, j)) << "\"";
      }
    }
    out << " x=\"" << FormatDouble(centre.x()) << "\" y=\"" << FormatDouble(centre.y()) << "\" z=\""
        << FormatDouble(centre.z()) << "\"/>\n";
    out << "      <intrinsic centerPointU=\"" << FormatDouble(in.cx * kQualisysSubpixels)
        << "\" centerPointV=\"" << FormatDouble(in.cy * kQualisysSubpixels) << "\" focalLengthU=\""
        << FormatDouble(in.fx * kQualisysSubpixels) << "\" focalLengthV=\""
        << FormatDouble(in.fy * kQualisysSubpixels) << "\" radialDistortion1=\""
        << FormatDouble(in.distortion[0]) << "\" radialDistortion2=\""
        << FormatDouble(in.distortion[1]) << "\" radialDistortion3=\""
        << FormatDouble(in.distortion[4]) << "\" sensorMaxU=\""
        << FormatDouble(in.width * kQualisysSubpixels) << "\" sensorMaxV=\""
        << FormatDouble(in.height * kQualisysSubpixels)
        << "\" sensorMinU=\"0.\" sensorMinV=\"0.\" skew=\"0.\" tangentalDistortion1=\""
        << FormatDouble(in.distortion[2]) << "\" tangentalDistortion2=\""
        << FormatDouble(in.distortion[3]) << "\"/>\n";
    out << "    </camera>\n";
  }
  out << "  </cameras>\n</calibration>\n";
  internal::WriteFileAtomically(path, out.str());
}

// ------------------------------------------------------------------ EasyMocap

// OpenCV FileStorage YAML (EasyMocap writes it with its own writer): the
// "%YAML:1.0" line blanked for yaml-cpp, keeping line numbers.
ConfigNode LoadOpenCvYaml(const fs::path& path) {
  std::string text = internal::ReadFileText(path);
  if (text.starts_with("%YAML")) {
    const std::size_t end = std::min(text.find('\n'), text.size());
    text.replace(0, end, end, ' ');
  }
  return ParseConfig(text, path);
}

Eigen::MatrixXd ReadOpenCvMatrix(const ConfigNode& root, const std::string& key, int rows,
                                 int cols) {
  const ConfigNode node = root.Required(key);
  if (!node.IsMap()) node.Fail("expected an !!opencv-matrix (rows, cols, dt, data)");
  const long long r = node.Required("rows").AsInteger(1, 64);
  const long long c = node.Required("cols").AsInteger(1, 64);
  const bool vector = rows == 1 || cols == 1;
  if (!(r == rows && c == cols) && !(vector && r * c == rows * cols)) {
    node.Fail("expected " + std::to_string(rows) + "x" + std::to_string(cols) + ", got " +
              std::to_string(r) + "x" + std::to_string(c));
  }
  const ConfigNode data = node.Required("data");
  if (!data.IsSequence() || data.size() != static_cast<std::size_t>(r * c)) {
    data.Fail("expected " + std::to_string(r * c) + " numbers");
  }
  Eigen::MatrixXd m(rows, cols);
  const double big = 1e300;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j)
      m(i, j) = data[static_cast<std::size_t>(i) * cols + j].AsNumber(-big, big);
  }
  return m;
}

// The distortion vector: 4 or 5 numbers, as a row or a column.
std::array<double, 5> ReadDistortion(const ConfigNode& root, const std::string& key) {
  const ConfigNode node = root.Required(key);
  if (!node.IsMap()) node.Fail("expected an !!opencv-matrix (rows, cols, dt, data)");
  const long long r = node.Required("rows").AsInteger(1, 64);
  const long long c = node.Required("cols").AsInteger(1, 64);
  const long long n = r * c;
  if ((r != 1 && c != 1) || (n != 4 && n != 5)) {
    node.Fail("expected 1x4 or 1x5 (k1 k2 p1 p2 [k3]), got " + std::to_string(r) + "x" +
              std::to_string(c));
  }
  const Eigen::MatrixXd m = ReadOpenCvMatrix(root, key, 1, static_cast<int>(n));
  std::array<double, 5> d{};
  for (long long k = 0; k < n; ++k) d[k] = m(0, k);
  return d;
}

std::pair<fs::path, fs::path> EasyMocapFiles(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return {path / "intri.yml", path / "extri.yml"};
  const fs::path folder = path.parent_path();
  return {folder / "intri.yml", folder / "extri.yml"};
}

Calibration ReadEasyMocap(const fs::path& path, const WorldChange& change) {
  const auto [intri_path, extri_path] = EasyMocapFiles(path);
  const ConfigNode intri = LoadOpenCvYaml(intri_path);
  const ConfigNode extri = LoadOpenCvYaml(extri_path);
  const std::vector<std::string> names = intri.Required("names").AsStrings();
  const std::vector<std::string> extri_names = extri.Required("names").AsStrings();
  if (names != extri_names) {
    extri["names"].Fail("names differ from " + intri_path.string() + "'s");
  }
  Calibration calibration;
  for (const std::string& name : names) {
    Camera camera;
    camera.name = name;
    const Eigen::MatrixXd K = ReadOpenCvMatrix(intri, "K_" + name, 3, 3);
    if (K(0, 1) != 0 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
      intri["K_" + name].Fail("expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
    }
    CameraIntrinsics& in = camera.intrinsics;
    in.fx = K(0, 0);
    in.fy = K(1, 1);
    in.cx = K(0, 2);
    in.cy = K(1, 2);
    in.distortion = ReadDistortion(intri, "dist_" + name);
    if (intri.Has("W_" + name) && intri.Has("H_" + name)) {
      in.width = static_cast<int>(intri["W_" + name].AsInteger(1, kMaxImageSide));
      in.height = static_cast<int>(intri["H_" + name].AsInteger(1, kMaxImageSide));
    } else {
      // EasyMocap's older files hold no image size: the principal point's
      // double is the best guess, and said so.
      in.width = std::max(1, static_cast<int>(std::lround(2 * in.cx + 1)));
      in.height = std::max(1, static_cast<int>(std::lround(2 * in.cy + 1)));
      spdlog::warn("{}: camera '{}' has no H_/W_ image size; taking {}x{} from its principal point",
                   intri_path.string(), name, in.width, in.height);
    }
    CheckIntrinsics(in, intri_path.string(), intri["K_" + name].line(), name);
    Eigen::Matrix3d r;
    if (extri.Has("Rot_" + name)) {
      r = CheckedRotation(ReadOpenCvMatrix(extri, "Rot_" + name, 3, 3), extri_path.string(),
                          extri["Rot_" + name].line(), "Rot_" + name);
    } else {
      r = FromRodrigues(ReadOpenCvMatrix(extri, "R_" + name, 3, 1));
    }
    const Eigen::Vector3d t = ReadOpenCvMatrix(extri, "T_" + name, 3, 1);
    SetExtrinsicsFromForeign(&camera, r, t, change);
    calibration.cameras.push_back(std::move(camera));
  }
  CheckUniqueNames(calibration, intri_path.string());
  return calibration;
}

void WriteOpenCvMatrix(std::ostringstream& out, const std::string& key, const Eigen::MatrixXd& m) {
  out << key << ": !!opencv-matrix\n  rows: " << m.rows() << "\n  cols: " << m.cols()
      << "\n  dt: d\n  data: [";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      out << (i + j == 0 ? " " : ", ") << FormatDouble(m(i, j));
    }
  }
  out << " ]\n";
}

std::string YamlName(const std::string& name) {
  std::string out = "\"";
  for (char c : name) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

void WriteEasyMocap(const fs::path& path, const Calibration& calibration,
                    const WorldChange& change) {
  std::error_code ec;
  if (path.extension().empty() && !fs::exists(path, ec)) fs::create_directories(path, ec);
  const auto [intri_path, extri_path] = EasyMocapFiles(path);
  for (const Camera& camera : calibration.cameras) {
    for (char c : camera.name) {
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') {
        throw InputError(intri_path.string() + ": camera name '" + camera.name +
                         "' cannot be an EasyMocap key (letters, digits, _ and - only)");
      }
    }
  }
  std::ostringstream intri, extri;
  for (std::ostringstream* out : {&intri, &extri}) {
    *out << "%YAML:1.0\n---\nnames:\n";
    for (const Camera& camera : calibration.cameras)
      *out << "  - " << YamlName(camera.name) << "\n";
  }
  for (const Camera& camera : calibration.cameras) {
    const CameraIntrinsics& in = camera.intrinsics;
    Eigen::Matrix3d K;
    K << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1;
    WriteOpenCvMatrix(intri, "K_" + camera.name, K);
    Eigen::MatrixXd d(1, 5);
    for (int k = 0; k < 5; ++k) d(0, k) = in.distortion[k];
    WriteOpenCvMatrix(intri, "dist_" + camera.name, d);
    intri << "H_" << camera.name << ": " << in.height << "\nW_" << camera.name << ": " << in.width
          << "\n";
    const Eigen::Matrix3d r = ForeignRotation(camera, change);
    WriteOpenCvMatrix(extri, "R_" + camera.name, ToRodrigues(r));
    WriteOpenCvMatrix(extri, "Rot_" + camera.name, r);
    WriteOpenCvMatrix(extri, "T_" + camera.name, ForeignTranslation(camera, change));
  }
  internal::WriteFileAtomically(intri_path, intri.str());
  internal::WriteFileAtomically(extri_path, extri.str());
}

bool NameStartsWith(const std::string& name, const std::string& prefix) {
  return name.size() >= prefix.size() &&
         std::equal(prefix.begin(), prefix.end(), name.begin(),
                    [](char a, char b) { return std::tolower(a) == std::tolower(b); });
}

}  // namespace

std::string_view FormatName(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::kScanimate:
      return "scanimate";
    case CalibrationFormat::kPose2Sim:
      return "pose2sim";
    case CalibrationFormat::kAnipose:
      return "anipose";
    case CalibrationFormat::kCaliscope:
      return "caliscope";
    case CalibrationFormat::kQualisys:
      return "qualisys";
    case CalibrationFormat::kEasyMocap:
      return "easymocap";
  }
  return "unknown";
}

CalibrationFormat ParseFormatName(std::string_view name, std::string_view where) {
  for (CalibrationFormat format : {CalibrationFormat::kScanimate, CalibrationFormat::kPose2Sim,
                                   CalibrationFormat::kAnipose, CalibrationFormat::kCaliscope,
                                   CalibrationFormat::kQualisys, CalibrationFormat::kEasyMocap}) {
    if (FormatName(format) == name) return format;
  }
  throw InputError(std::string(where) + ": '" + std::string(name) +
                   "' is not one of scanimate, pose2sim, anipose, caliscope, qualisys, easymocap");
}

CalibrationFormat DetectFormat(const fs::path& path, bool for_writing) {
  const std::string name = path.filename().string();
  std::error_code ec;
  if (name.ends_with(".qca.txt")) return CalibrationFormat::kQualisys;
  if (name == "intri.yml" || name == "extri.yml") return CalibrationFormat::kEasyMocap;
  if (fs::is_directory(path, ec) || (for_writing && path.extension().empty())) {
    return CalibrationFormat::kEasyMocap;
  }
  if (path.extension() == ".yaml" || path.extension() == ".yml")
    return CalibrationFormat::kScanimate;
  if (path.extension() == ".toml") {
    if (!for_writing && fs::exists(path, ec)) {
      const internal::TomlDocument document =
          internal::ParseToml(internal::ReadFileText(path), path.string());
      for (const TomlTable& table : document.tables) {
        if (table.Find("port")) return CalibrationFormat::kCaliscope;
      }
    }
    if (name.starts_with("Calib")) return CalibrationFormat::kPose2Sim;
    if (NameStartsWith(name, "calibration.toml")) return CalibrationFormat::kAnipose;
  }
  throw InputError(path.string() +
                   ": cannot tell the calibration format from its name (give it: pose2sim, "
                   "anipose, caliscope, qualisys, easymocap or scanimate)");
}

bool FormatOptions::IsValid(std::string* why) const {
  if (length_unit_m && !(*length_unit_m > 0 && *length_unit_m < 1e6)) {
    if (why) *why = "FormatOptions: length_unit_m must be positive";
    return false;
  }
  return true;
}

Eigen::Matrix3d OursFromForeignWorld(WorldUp up) {
  if (up != WorldUp::kZ) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d a;
  a << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // (x, y, z) z up -> (x, z, -y) y up
  return a;
}

WorldUp DefaultWorldUp(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::kScanimate:
      return WorldUp::kY;
    case CalibrationFormat::kPose2Sim:
    case CalibrationFormat::kQualisys:
    case CalibrationFormat::kEasyMocap:
      return WorldUp::kZ;
    case CalibrationFormat::kAnipose:
    case CalibrationFormat::kCaliscope:
      return WorldUp::kKeep;
  }
  return WorldUp::kKeep;
}

double DefaultLengthUnit(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::kAnipose:
    case CalibrationFormat::kQualisys:
      return 1e-3;  // both in millimetres
    default:
      return 1.0;
  }
}

Calibration ImportCalibration(const fs::path& path, CalibrationFormat format,
                              const FormatOptions& options) {
  WorldChange change = ChangeFor(format, options);
  switch (format) {
    case CalibrationFormat::kScanimate: {
      Calibration calibration = ReadCalibration(path);
      for (Camera& camera : calibration.cameras) {
        SetExtrinsicsFromForeign(&camera, camera.rotation_cam_from_world,
                                 camera.translation_cam_from_world, change);
      }
      return calibration;
    }
    case CalibrationFormat::kPose2Sim:
    case CalibrationFormat::kAnipose:
    case CalibrationFormat::kCaliscope:
      return ReadToml(path, format, change);
    case CalibrationFormat::kQualisys:
      return ReadQualisys(path, change);
    case CalibrationFormat::kEasyMocap:
      return ReadEasyMocap(path, change);
  }
  throw std::logic_error("ImportCalibration: unknown format");
}

void ExportCalibration(const fs::path& path, const Calibration& calibration,
                       CalibrationFormat format, const FormatOptions& options) {
  const WorldChange change = ChangeFor(format, options);
  CheckUniqueNames(calibration, path.string());
  switch (format) {
    case CalibrationFormat::kScanimate: {
      Calibration out = calibration;
      for (Camera& camera : out.cameras) {
        camera.rotation_cam_from_world = ForeignRotation(camera, change);
        camera.translation_cam_from_world = ForeignTranslation(camera, change);
      }
      WriteCalibration(path, out);
      return;
    }
    case CalibrationFormat::kPose2Sim:
    case CalibrationFormat::kAnipose:
    case CalibrationFormat::kCaliscope:
      WriteToml(path, calibration, format, change);
      return;
    case CalibrationFormat::kQualisys:
      WriteQualisys(path, calibration, change);
      return;
    case CalibrationFormat::kEasyMocap:
      WriteEasyMocap(path, calibration, change);
      return;
  }
  throw std::logic_error("ExportCalibration: unknown format");
}

}  // namespace scanimate::calibration
