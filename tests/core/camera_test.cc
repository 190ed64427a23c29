#include "scanimate/core/camera.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "scanimate/core/error.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

using test_support::InputErrorOf;
using test_support::TempFolder;

Camera RandomCamera(std::mt19937* rng, const std::string& name) {
  std::uniform_real_distribution<double> unit(-1, 1);
  Camera camera;
  camera.name = name;
  camera.intrinsics.width = 640 + static_cast<int>(100 * std::abs(unit(*rng)));
  camera.intrinsics.height = 480;
  camera.intrinsics.fx = 500 + 50 * unit(*rng);
  camera.intrinsics.fy = camera.intrinsics.fx + 5 * unit(*rng);
  camera.intrinsics.cx = 320 + 10 * unit(*rng);
  camera.intrinsics.cy = 240 + 10 * unit(*rng);
  camera.intrinsics.distortion = {-0.1 + 0.05 * unit(*rng), 0.02 * unit(*rng), 0.002 * unit(*rng),
                                  0.002 * unit(*rng), 0.01 * unit(*rng)};
  const Eigen::Vector3d axis = Eigen::Vector3d(unit(*rng), unit(*rng), unit(*rng)).normalized();
  camera.rotation_cam_from_world = Eigen::AngleAxisd(3 * unit(*rng), axis).toRotationMatrix();
  camera.translation_cam_from_world = Eigen::Vector3d(unit(*rng), unit(*rng), 4 + unit(*rng));
  return camera;
}

Calibration RandomCalibration(int cameras, unsigned seed) {
  std::mt19937 rng(seed);
  Calibration calibration;
  for (int i = 0; i < cameras; ++i) {
    calibration.cameras.push_back(RandomCamera(&rng, "cam" + std::to_string(i)));
  }
  return calibration;
}

// World points in front of `camera`, within about its field of view.
std::vector<Eigen::Vector3d> PointsInView(const Camera& camera, std::mt19937* rng, int count) {
  std::uniform_real_distribution<double> unit(-1, 1);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d in_camera(0.6 * unit(*rng), 0.5 * unit(*rng), 1);
    const Eigen::Vector3d scaled = in_camera * (2 + unit(*rng));
    points.push_back(camera.rotation_cam_from_world.transpose() *
                     (scaled - camera.translation_cam_from_world));
  }
  return points;
}

// cv::projectPoints of `points` with the camera given as OpenCV matrices.
std::vector<cv::Point2d> OpenCvProject(const std::vector<Eigen::Vector3d>& points, const cv::Mat& K,
                                       const cv::Mat& distortion, const cv::Mat& R,
                                       const cv::Mat& t) {
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : points) object.emplace_back(p.x(), p.y(), p.z());
  cv::Mat rvec;
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, t, K, distortion, image);
  return image;
}

TEST(CameraTest, ProjectMatchesOpenCvProjectPoints) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Camera camera = RandomCamera(&rng, "c");
    const CameraIntrinsics& in = camera.intrinsics;
    const cv::Mat K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
    const cv::Mat distortion(1, 5, CV_64F, const_cast<double*>(in.distortion.data()));
    cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R.at<double>(r, c) = camera.rotation_cam_from_world(r, c);
      t.at<double>(r) = camera.translation_cam_from_world(r);
    }
    const std::vector<Eigen::Vector3d> points = PointsInView(camera, &rng, 50);
    const std::vector<cv::Point2d> expected = OpenCvProject(points, K, distortion, R, t);
    for (std::size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(points[i], &pixel));
      EXPECT_NEAR(pixel.x(), expected[i].x, 1e-6);
      EXPECT_NEAR(pixel.y(), expected[i].y, 1e-6);
    }
  }
}

TEST(CameraTest, PointsBehindTheCameraDoNotProject) {
  std::mt19937 rng(3);
  const Camera camera = RandomCamera(&rng, "c");
  const Eigen::Vector3d centre = camera.CentreInWorld();
  EXPECT_NEAR((camera.rotation_cam_from_world * centre + camera.translation_cam_from_world).norm(),
              0, 1e-12);
  const Eigen::Vector3d forward = camera.rotation_cam_from_world.row(2).transpose();
  Eigen::Vector2d pixel(-7, -7);
  EXPECT_FALSE(camera.Project(centre - forward, &pixel));
  EXPECT_FALSE(camera.Project(centre, &pixel));
  EXPECT_EQ(pixel, Eigen::Vector2d(-7, -7));
  EXPECT_TRUE(camera.Project(centre + forward, &pixel));
  // On the optical axis: the principal point.
  EXPECT_NEAR(pixel.x(), camera.intrinsics.cx, 1e-9);
  EXPECT_NEAR(pixel.y(), camera.intrinsics.cy, 1e-9);
}

TEST(CalibrationFileTest, WriteThenReadIsIdentical) {
  TempFolder folder("calibration");
  const Calibration written = RandomCalibration(8, 11);
  WriteCalibration(folder / "calibration.yaml", written);
  const Calibration read = ReadCalibration(folder / "calibration.yaml");
  ASSERT_EQ(read.cameras.size(), written.cameras.size());
  for (std::size_t i = 0; i < read.cameras.size(); ++i) {
    const Camera& a = written.cameras[i];
    const Camera& b = read.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.intrinsics.width, b.intrinsics.width);
    EXPECT_EQ(a.intrinsics.height, b.intrinsics.height);
    EXPECT_EQ(a.intrinsics.fx, b.intrinsics.fx);
    EXPECT_EQ(a.intrinsics.fy, b.intrinsics.fy);
    EXPECT_EQ(a.intrinsics.cx, b.intrinsics.cx);
    EXPECT_EQ(a.intrinsics.cy, b.intrinsics.cy);
    EXPECT_EQ(a.intrinsics.distortion, b.intrinsics.distortion);
    EXPECT_EQ(a.rotation_cam_from_world, b.rotation_cam_from_world);
    EXPECT_EQ(a.translation_cam_from_world, b.translation_cam_from_world);
  }
  // No temporary file left beside it.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder.path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST(CalibrationFileTest, OpenCvReadsTheFileAndProjectsLikeCamera) {
  TempFolder folder("calibration");
  const Calibration calibration = RandomCalibration(3, 5);
  const std::filesystem::path file = folder / "calibration.yaml";
  WriteCalibration(file, calibration);
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<int>(fs["camera_count"]), 3);
  ASSERT_EQ(fs["camera_names"].size(), 3u);
  EXPECT_EQ(static_cast<std::string>(fs["camera_names"][1]), "cam1");
  std::mt19937 rng(1);
  for (int i = 0; i < 3; ++i) {
    const cv::FileNode node = fs["cameras"][i];
    EXPECT_EQ(static_cast<std::string>(node["name"]), calibration.cameras[i].name);
    EXPECT_EQ(static_cast<int>(node["image_width"]), calibration.cameras[i].intrinsics.width);
    cv::Mat K, distortion, R, t;
    node["K"] >> K;
    node["distortion"] >> distortion;
    node["R"] >> R;
    node["t"] >> t;
    ASSERT_EQ(K.size(), cv::Size(3, 3));
    ASSERT_EQ(distortion.total(), 5u);
    const std::vector<Eigen::Vector3d> points = PointsInView(calibration.cameras[i], &rng, 30);
    const std::vector<cv::Point2d> expected = OpenCvProject(points, K, distortion, R, t);
    for (std::size_t k = 0; k < points.size(); ++k) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(calibration.cameras[i].Project(points[k], &pixel));
      EXPECT_NEAR(pixel.x(), expected[k].x, 1e-6);
      EXPECT_NEAR(pixel.y(), expected[k].y, 1e-6);
    }
  }
}

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

TEST(CalibrationFileTest, MissingKeyNamesFileAndKey) {
  TempFolder folder("calibration");
  const std::filesystem::path good = folder / "good.yaml";
  WriteCalibration(good, RandomCalibration(3, 2));
  const std::string text = ReadText(good);
  // Drop camera 1's translation.
  std::size_t at = text.find("name: cam1");
  ASSERT_NE(at, std::string::npos);
  at = text.find("\n      t: ", at);
  ASSERT_NE(at, std::string::npos);
  const std::size_t end = text.find("\n   -", at + 1);
  const std::filesystem::path bad = folder / "no_t.yaml";
  WriteText(bad, text.substr(0, at) + text.substr(end == std::string::npos ? text.size() : end));
  const std::string message = InputErrorOf([&] { ReadCalibration(bad); });
  EXPECT_NE(message.find(bad.string()), std::string::npos) << message;
  EXPECT_NE(message.find("cameras[1].t"), std::string::npos) << message;

  // The count at the top disagreeing with the cameras.
  std::string counted = text;
  const std::size_t count_at = counted.find("camera_count: 3");
  ASSERT_NE(count_at, std::string::npos);
  counted.replace(count_at, 15, "camera_count: 4");
  const std::filesystem::path wrong_count = folder / "count.yaml";
  WriteText(wrong_count, counted);
  const std::string count_message = InputErrorOf([&] { ReadCalibration(wrong_count); });
  EXPECT_NE(count_message.find(wrong_count.string()), std::string::npos) << count_message;
  EXPECT_NE(count_message.find("camera_count"), std::string::npos) << count_message;

  // A malformed matrix.
  std::string broken = text;
  const std::size_t rows_at = broken.find("rows: 3");
  ASSERT_NE(rows_at, std::string::npos);
  broken.replace(rows_at, 7, "rows: 2");
  const std::filesystem::path bad_matrix = folder / "matrix.yaml";
  WriteText(bad_matrix, broken);
  const std::string matrix_message = InputErrorOf([&] { ReadCalibration(bad_matrix); });
  EXPECT_NE(matrix_message.find(bad_matrix.string()), std::string::npos) << matrix_message;
  EXPECT_NE(matrix_message.find("cameras[0].K"), std::string::npos) << matrix_message;
}

TEST(CalibrationFileTest, TruncatedFileNamesFileAndKey) {
  TempFolder folder("calibration");
  const std::filesystem::path good = folder / "good.yaml";
  WriteCalibration(good, RandomCalibration(4, 9));
  const std::string text = ReadText(good);
  // Cut at many places: every cut is an InputError naming the file; a cut
  // between cameras names the key it misses.
  for (double fraction : {0.05, 0.2, 0.37, 0.5, 0.63, 0.81, 0.97}) {
    const std::filesystem::path cut = folder / "cut.yaml";
    WriteText(cut, text.substr(0, static_cast<std::size_t>(fraction * text.size())));
    const std::string message = InputErrorOf([&] { ReadCalibration(cut); });
    EXPECT_NE(message.find(cut.string()), std::string::npos) << fraction << ": " << message;
  }
  const std::size_t before_cam3 = text.find("\n   -\n", text.find("name: cam2"));
  ASSERT_NE(before_cam3, std::string::npos);
  const std::filesystem::path cut = folder / "three.yaml";
  WriteText(cut, text.substr(0, before_cam3));
  const std::string message = InputErrorOf([&] { ReadCalibration(cut); });
  EXPECT_NE(message.find(cut.string()), std::string::npos) << message;
  EXPECT_NE(message.find("camera_count"), std::string::npos) << message;

  const std::string missing = InputErrorOf([&] { ReadCalibration(folder / "absent.yaml"); });
  EXPECT_NE(missing.find("absent.yaml"), std::string::npos) << missing;
}

TEST(CalibrationFileTest, InvalidCamerasAreNotWritten) {
  TempFolder folder("calibration");
  Calibration calibration = RandomCalibration(2, 4);
  calibration.cameras[1].rotation_cam_from_world(0, 0) += 0.1;
  EXPECT_THROW(WriteCalibration(folder / "c.yaml", calibration), std::invalid_argument);
  calibration = RandomCalibration(2, 4);
  calibration.cameras[1].name = calibration.cameras[0].name;
  EXPECT_THROW(WriteCalibration(folder / "c.yaml", calibration), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(folder / "c.yaml"));
}

// The file as OpenCV tools write it (cv::FileStorage, whatever its layout:
// float distortion as a 5x1 column, keys of their own) is read as written.
TEST(CalibrationFileTest, ReadsWhatOpenCvFileStorageWrites) {
  TempFolder folder("calibration");
  const Calibration calibration = RandomCalibration(2, 21);
  const std::filesystem::path file = folder / "opencv.yaml";
  {
    cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
    fs << "calibration_time"
       << "Wed Dec 16 12:00:00 2026";
    fs << "camera_count" << 2;
    fs << "camera_names"
       << "["
       << "cam0"
       << "cam1"
       << "]";
    fs << "cameras"
       << "[";
    for (const Camera& camera : calibration.cameras) {
      const CameraIntrinsics& in = camera.intrinsics;
      const cv::Mat K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
      cv::Mat distortion(5, 1, CV_32F);
      for (int k = 0; k < 5; ++k) distortion.at<float>(k) = static_cast<float>(in.distortion[k]);
      cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F);
      for (int r = 0; r < 3; ++r) {
        t.at<double>(r) = camera.translation_cam_from_world(r);
        for (int c = 0; c < 3; ++c) R.at<double>(r, c) = camera.rotation_cam_from_world(r, c);
      }
      fs << "{"
         << "name" << camera.name << "image_width" << in.width << "image_height" << in.height << "K"
         << K << "distortion" << distortion << "R" << R << "t" << t << "rms" << 0.25 << "}";
    }
    fs << "]";
  }
  const Calibration read = ReadCalibration(file);
  ASSERT_EQ(read.cameras.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const Camera& a = calibration.cameras[i];
    const Camera& b = read.cameras[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.intrinsics.width, a.intrinsics.width);
    EXPECT_EQ(b.intrinsics.fx, a.intrinsics.fx);
    EXPECT_EQ(b.intrinsics.cy, a.intrinsics.cy);
    for (int k = 0; k < 5; ++k) {
      // Written as floats with 9 digits: the same float, not the same double.
      EXPECT_EQ(static_cast<float>(b.intrinsics.distortion[k]),
                static_cast<float>(a.intrinsics.distortion[k]));
    }
    EXPECT_EQ(b.rotation_cam_from_world, a.rotation_cam_from_world);
    EXPECT_EQ(b.translation_cam_from_world, a.translation_cam_from_world);
  }
}

// Names that are not plain words are quoted so that both readers, ours and
// OpenCV's, get the same string back.
TEST(CalibrationFileTest, AwkwardCameraNamesRoundTripThroughBothReaders) {
  TempFolder folder("calibration");
  const std::vector<std::string> names = {"cam 0",  "true", "1",    "a\"b\\c", "-x",
                                          "#not a", "null", "k: v", "[0]",     "caméra"};
  Calibration calibration = RandomCalibration(static_cast<int>(names.size()), 3);
  for (std::size_t i = 0; i < names.size(); ++i) calibration.cameras[i].name = names[i];
  const std::filesystem::path file = folder / "calibration.yaml";
  WriteCalibration(file, calibration);
  const Calibration read = ReadCalibration(file);
  ASSERT_EQ(read.cameras.size(), names.size());
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(read.cameras[i].name, names[i]);
    EXPECT_EQ(static_cast<std::string>(fs["camera_names"][static_cast<int>(i)]), names[i]);
    EXPECT_EQ(static_cast<std::string>(fs["cameras"][static_cast<int>(i)]["name"]), names[i]);
  }
  calibration.cameras[0].name = "new\nline";
  EXPECT_THROW(WriteCalibration(file, calibration), std::invalid_argument);
}

// Every mistake is "FILE:LINE: KEY: what", LINE the line of the value at
// fault (docs/calibration.md).
TEST(CalibrationFileTest, ErrorsNameTheFileTheLineAndTheKey) {
  TempFolder folder("calibration");
  const std::filesystem::path good = folder / "good.yaml";
  WriteCalibration(good, RandomCalibration(2, 8));
  const std::string text = ReadText(good);
  // The 1-based line of the first `what` after `after`.
  const auto line_of = [&](const std::string& what, const std::string& after) {
    const std::size_t at = text.find(what, text.find(after));
    EXPECT_NE(at, std::string::npos) << what;
    return std::to_string(1 + std::count(text.begin(), text.begin() + at, '\n'));
  };
  const auto replaced = [&](const std::string& after, const std::string& from,
                            const std::string& to) {
    std::string changed = text;
    const std::size_t at = changed.find(from, changed.find(after));
    EXPECT_NE(at, std::string::npos) << from;
    return changed.replace(at, from.size(), to);
  };
  const std::filesystem::path bad = folder / "bad.yaml";
  struct Row {
    std::string text, expected;
  };
  const std::string f = bad.string() + ":";
  const std::vector<Row> rows = {
      {replaced("name: cam1", "R: !!opencv-matrix", "Q: !!opencv-matrix"),
       f + line_of("name: cam1", "cameras:") + ": cameras[1].R: missing"},
      {replaced("name: cam0", "data: [ ", "data: [ 2., "),
       f + line_of("data: [", "name: cam0") + ": cameras[0].K.data: holds 10 numbers"},
      {replaced("name: cam0", "dt: d", "dt: 3d"),
       f + line_of("dt: d", "name: cam0") + ": cameras[0].K.dt: '3d' is not a one-channel"},
      {replaced("name: cam0", "rows: 3", "rows: 2"),
       f + line_of("K: ", "name: cam0") + ": cameras[0].K: expected a 3x3 !!opencv-matrix"},
      {replaced("name: cam1", "image_width: ", "image_width: 1e400 #"),
       f + line_of("image_width", "name: cam1") + ": cameras[1].image_width: '1e400'"},
      {replaced("name: cam1", "image_height: 480", "image_height: 480\n      image_height: 2"),
       f + std::to_string(std::stoi(line_of("image_height", "name: cam1")) + 1) +
           ": cameras[1].image_height: appears twice"},
      {replaced("", "version: 1", "version: 2"), f + "3: version: unsupported"},
      {replaced("", "camera_count: 2", "camera_count: 3"),
       f + line_of("   -", "cameras:") + ": cameras: holds 2 cameras but camera_count is 3"},
      {replaced("", "   - cam1", "   - cam9"),
       f + line_of("name: cam1", "") + ": cameras[1].name: 'cam1' but camera_names[1] is 'cam9'"},
      {replaced("", "name: cam1", "name: cam0"),
       f + line_of("name: cam1", "") + ": cameras[1].name: 'cam0' but camera_names[1] is 'cam1'"},
      {replaced("name: cam1",
                "R: !!opencv-matrix\n         rows: 3\n         cols: 3\n"
                "         dt: d\n         data: [ ",
                "R: !!opencv-matrix\n         rows: 3\n         cols: 3\n"
                "         dt: d\n         data: [ -"),
       f + line_of("R: ", "name: cam1") + ": cameras[1].R: not a rotation"},
      {replaced("name: cam0", "0., ", ".nan, "),
       f + line_of("0., ", "name: cam0") + ": cameras[0].K.data[1]: '.nan' is not a finite"},
      {"%YAML:1.0 [ K: ![a[b dt: d\n :    -\n", bad.string() + ": line 1: expected the directive"},
      {"%YAML:1.0\n---\n- a\n- b\n", f + "3: not a calibration file"},
      {"", f + "1: not a calibration file"},
  };
  for (const Row& row : rows) {
    WriteText(bad, row.text);
    EXPECT_THAT(InputErrorOf([&] { ReadCalibration(bad); }), ::testing::HasSubstr(row.expected));
  }
}

// The inputs on which OpenCV's FileStorage parser looped forever or
// crashed (found by fuzz_calibration): each one is refused, naming the file.
TEST(CalibrationFileTest, TheFuzzersInputsAreRefusedAsBadInput) {
  const std::filesystem::path corpus =
      std::filesystem::path(SCANIMATE_SOURCE_DIR) / "tests/fuzz/corpus/calibration";
  int inputs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(corpus)) {
    EXPECT_THAT(InputErrorOf([&] { ReadCalibration(entry.path()); }),
                ::testing::HasSubstr(entry.path().string()));
    ++inputs;
  }
  EXPECT_GE(inputs, 6);
  // A device that never ends is read only up to the size limit.
  EXPECT_THAT(InputErrorOf([] { ReadCalibration("/dev/zero"); }),
              ::testing::HasSubstr("/dev/zero"));
}

}  // namespace
}  // namespace scanimate
