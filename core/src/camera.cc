#include "scanimate/core/camera.h"

#include "file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <system_error>

#include <yaml-cpp/yaml.h>
#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "scanimate/core/error.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;

constexpr int kFormatVersion = 1;

[[noreturn]] void Fail(const fs::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

// Empty when the camera is usable; otherwise "KEY: problem" with the key of
// the calibration file at fault.
std::string CameraProblem(const Camera& camera) {
  if (camera.name.empty()) return "name: empty";
  const CameraIntrinsics& in = camera.intrinsics;
  if (in.width <= 0 || in.height <= 0) {
    return "image_width/image_height: must be positive, got " + std::to_string(in.width) + "x" +
           std::to_string(in.height);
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

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

// Reads a rows x cols double matrix from `node`, or fails naming `key`.
Eigen::MatrixXd ReadMatrix(const fs::path& file, const cv::FileNode& node, const std::string& key,
                           int rows, int cols) {
  if (node.empty() || node.isNone()) Fail(file, "missing key " + key);
  // The declared size first: OpenCV would allocate whatever rows x cols
  // the file claims before reading a single element.
  if (node.isMap()) {
    const cv::FileNode declared_rows = node["rows"], declared_cols = node["cols"];
    if (!declared_rows.isInt() || !declared_cols.isInt() ||
        static_cast<long long>(static_cast<int>(declared_rows)) * static_cast<int>(declared_cols) !=
            static_cast<long long>(rows) * cols) {
      Fail(file, key + ": expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                     " opencv-matrix (rows and cols)");
    }
  }
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& error) {
    Fail(file, key + ": not a matrix (" + error.msg + ")");
  }
  if (m.empty()) Fail(file, key + ": not an opencv-matrix");
  if (m.channels() != 1 || m.rows * m.cols != rows * cols ||
      (m.rows != rows && !(rows == 1 || cols == 1))) {
    Fail(file, key + ": expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                   " matrix, got " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + "x" +
                   std::to_string(m.channels()));
  }
  m = m.reshape(1, rows);
  cv::Mat d;
  m.convertTo(d, CV_64F);
  Eigen::MatrixXd out(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) out(r, c) = d.at<double>(r, c);
  }
  if (!out.allFinite()) Fail(file, key + ": not finite");
  return out;
}

int ReadInt(const fs::path& file, const cv::FileNode& node, const std::string& key) {
  if (node.empty() || node.isNone()) Fail(file, "missing key " + key);
  if (!node.isInt()) Fail(file, key + ": expected an integer");
  return static_cast<int>(node);
}

std::string ReadString(const fs::path& file, const cv::FileNode& node, const std::string& key) {
  if (node.empty() || node.isNone()) Fail(file, "missing key " + key);
  if (!node.isString()) Fail(file, key + ": expected a string");
  return static_cast<std::string>(node);
}

}  // namespace

Eigen::Vector3d Camera::CentreInWorld() const {
  return -rotation_cam_from_world.transpose() * translation_cam_from_world;
}

Eigen::Vector2d Camera::DistortAndProject(const Eigen::Vector2d& normalised) const {
  const auto& d = intrinsics.distortion;
  const double x = normalised.x(), y = normalised.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + ((d[4] * r2 + d[1]) * r2 + d[0]) * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {intrinsics.fx * xd + intrinsics.cx, intrinsics.fy * yd + intrinsics.cy};
}

bool Camera::Project(const Eigen::Vector3d& world, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d c = rotation_cam_from_world * world + translation_cam_from_world;
  if (!(c.z() > 0)) return false;
  *pixel = DistortAndProject(Eigen::Vector2d(c.x() / c.z(), c.y() / c.z()));
  return true;
}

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
  std::string text;
  try {
    cv::FileStorage fs(
        ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "version" << kFormatVersion;
    fs << "camera_count" << static_cast<int>(calibration.cameras.size());
    fs << "camera_names"
       << "[";
    for (const Camera& camera : calibration.cameras) fs << camera.name;
    fs << "]";
    fs << "cameras"
       << "[";
    for (const Camera& camera : calibration.cameras) {
      const CameraIntrinsics& in = camera.intrinsics;
      Eigen::Matrix3d K;
      K << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1;
      Eigen::Matrix<double, 1, 5> distortion;
      for (int k = 0; k < 5; ++k) distortion(k) = in.distortion[k];
      fs << "{";
      fs << "name" << camera.name;
      fs << "image_width" << in.width;
      fs << "image_height" << in.height;
      fs << "K" << ToCv(K);
      fs << "distortion" << ToCv(distortion);
      fs << "R" << ToCv(camera.rotation_cam_from_world);
      fs << "t" << ToCv(camera.translation_cam_from_world);
      fs << "}";
    }
    fs << "]";
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& error) {
    Fail(file, "cannot format the calibration: " + error.msg);
  }
  internal::WriteFileAtomically(file, text);
}

Calibration ReadCalibration(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) Fail(file, "no such file");
  if (fs::is_directory(file, ec)) Fail(file, "is a directory, not a file");
  {
    // OpenCV's YAML reader loops forever on some malformed files (a directive
    // line with more on it, unclosed brackets: found by fuzz_calibration), so
    // the file must first be well-formed YAML to yaml-cpp, which fails with a
    // line instead. OpenCV's "%YAML:1.0" directive is not YAML 1.2: blanked,
    // keeping the line numbers.
    std::ifstream in(file, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t first_end = std::min(text.find('\n'), text.size());
    std::string first_line = text.substr(0, first_end);
    if (!first_line.empty() && first_line.back() == '\r') first_line.pop_back();
    if (first_line.rfind('%', 0) == 0) {
      if (first_line != "%YAML:1.0" && first_line != "%YAML 1.0") {
        Fail(file, "line 1: expected the directive '%YAML:1.0' alone on its line");
      }
      text.replace(0, first_end, first_end, ' ');
    }
    if (text.find('\0') != std::string::npos) Fail(file, "holds NUL bytes: not a YAML file");
    try {
      (void)YAML::Load(text);
    } catch (const YAML::Exception& error) {
      Fail(file, "line " + std::to_string(error.mark.line + 1) + ": not well-formed YAML (" +
                     error.msg + ")");
    }
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(file.string(), cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML)) {
      Fail(file, "cannot open as OpenCV FileStorage YAML");
    }
  } catch (const cv::Exception& error) {
    Fail(file, "not readable as OpenCV FileStorage YAML (truncated or malformed): " + error.msg);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& error) {
    // OpenCV's parser lets standard exceptions escape on some garbage (a NUL
    // inside a key gives std::length_error): still bad input, not a crash.
    Fail(file, std::string("not readable as OpenCV FileStorage YAML (malformed): ") + error.what());
  }
  Calibration calibration;
  try {
    const cv::FileNode version = fs["version"];
    if (!version.empty() && !version.isNone()) {
      if (!version.isInt() || static_cast<int>(version) != kFormatVersion) {
        Fail(file, "version: unsupported (this build reads version " +
                       std::to_string(kFormatVersion) + ")");
      }
    }
    const int count = ReadInt(file, fs["camera_count"], "camera_count");
    if (count < 0) Fail(file, "camera_count: negative");
    const cv::FileNode cameras = fs["cameras"];
    if (cameras.empty() || cameras.isNone()) Fail(file, "missing key cameras");
    if (!cameras.isSeq()) Fail(file, "cameras: expected a sequence");
    if (static_cast<int>(cameras.size()) != count) {
      Fail(file, "cameras: holds " + std::to_string(cameras.size()) +
                     " cameras but camera_count is " + std::to_string(count) +
                     " (truncated file?)");
    }
    const cv::FileNode names = fs["camera_names"];
    if (names.empty() || names.isNone()) Fail(file, "missing key camera_names");
    if (!names.isSeq() || static_cast<int>(names.size()) != count) {
      Fail(file, "camera_names: expected a sequence of camera_count names");
    }
    std::set<std::string> seen;
    for (int i = 0; i < count; ++i) {
      const cv::FileNode node = cameras[i];
      const std::string prefix = "cameras[" + std::to_string(i) + "].";
      if (!node.isMap()) Fail(file, prefix.substr(0, prefix.size() - 1) + ": expected a map");
      Camera camera;
      camera.name = ReadString(file, node["name"], prefix + "name");
      const std::string listed =
          ReadString(file, names[i], "camera_names[" + std::to_string(i) + "]");
      if (listed != camera.name) {
        Fail(file, prefix + "name: '" + camera.name + "' but camera_names[" + std::to_string(i) +
                       "] is '" + listed + "'");
      }
      if (!seen.insert(camera.name).second) {
        Fail(file, prefix + "name: duplicate camera name '" + camera.name + "'");
      }
      CameraIntrinsics& in = camera.intrinsics;
      in.width = ReadInt(file, node["image_width"], prefix + "image_width");
      in.height = ReadInt(file, node["image_height"], prefix + "image_height");
      const Eigen::MatrixXd K = ReadMatrix(file, node["K"], prefix + "K", 3, 3);
      if (K(0, 1) != 0 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
        Fail(file, prefix + "K: expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
      }
      in.fx = K(0, 0);
      in.fy = K(1, 1);
      in.cx = K(0, 2);
      in.cy = K(1, 2);
      const Eigen::MatrixXd distortion =
          ReadMatrix(file, node["distortion"], prefix + "distortion", 1, 5);
      for (int k = 0; k < 5; ++k) in.distortion[k] = distortion(0, k);
      camera.rotation_cam_from_world = ReadMatrix(file, node["R"], prefix + "R", 3, 3);
      camera.translation_cam_from_world = ReadMatrix(file, node["t"], prefix + "t", 3, 1);
      const std::string problem = CameraProblem(camera);
      if (!problem.empty()) Fail(file, prefix + problem);
      calibration.cameras.push_back(std::move(camera));
    }
  } catch (const cv::Exception& error) {
    Fail(file, "malformed: " + error.msg);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& error) {
    Fail(file, std::string("malformed: ") + error.what());
  }
  return calibration;
}

}  // namespace scanimate
