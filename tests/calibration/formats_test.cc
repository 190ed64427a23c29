#include "scanimate/calibration/formats.h"

#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "../../calibration/src/toml_reader.h"
#include "../../calibration/src/xml_reader.h"
#include "scanimate/core/error.h"
#include "testing/temp_folder.h"

namespace scanimate::calibration {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;

// Three cameras round a y-up world, with distortion, none at a simple pose.
Calibration KnownRig() {
  Calibration rig;
  for (int c = 0; c < 3; ++c) {
    Camera camera;
    camera.name = "cam" + std::to_string(c);
    camera.intrinsics = {1088 + 16 * c,
                         1920 - 8 * c,
                         1681.3 + c,
                         1679.9 - c,
                         540.25 + c,
                         951.5 - c,
                         {-0.047 + 0.001 * c, 0.137, 0.0006, -0.0005, 0.01 * c}};
    const double azimuth = 0.4 + 2.1 * c;
    const Eigen::Vector3d centre(3.5 * std::sin(azimuth), 1.9 + 0.1 * c, 3.5 * std::cos(azimuth));
    // Look at (0, 1, 0), camera y down.
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 1, 0) - centre).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d(0, -1, 0).cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, y, z;
    camera.rotation_cam_from_world =
        world_from_cam.transpose() *
        Eigen::AngleAxisd(0.02 * c, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    camera.translation_cam_from_world = -camera.rotation_cam_from_world * centre;
    rig.cameras.push_back(camera);
  }
  return rig;
}

std::vector<Eigen::Vector3d> WorldPoints() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 27; ++i) {
    points.emplace_back(-0.8 + 0.8 * (i % 3), 0.2 + 0.8 * ((i / 3) % 3), -0.8 + 0.8 * (i / 9));
  }
  return points;
}

void ExpectSamePixels(const Calibration& a, const Calibration& b, double tolerance_px) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (std::size_t c = 0; c < a.cameras.size(); ++c) {
    EXPECT_EQ(a.cameras[c].name, b.cameras[c].name);
    EXPECT_EQ(a.cameras[c].intrinsics.width, b.cameras[c].intrinsics.width);
    EXPECT_EQ(a.cameras[c].intrinsics.height, b.cameras[c].intrinsics.height);
    int projected = 0;
    for (const Eigen::Vector3d& x : WorldPoints()) {
      Eigen::Vector2d pa, pb;
      const bool in_a = a.cameras[c].Project(x, &pa);
      ASSERT_EQ(in_a, b.cameras[c].Project(x, &pb));
      if (!in_a) continue;
      ++projected;
      EXPECT_LT((pa - pb).norm(), tolerance_px) << a.cameras[c].name << " " << x.transpose();
    }
    EXPECT_GT(projected, 10);
  }
}

class RoundTrip : public ::testing::TestWithParam<CalibrationFormat> {};

TEST_P(RoundTrip, WriteThenReadGivesTheSameCamerasAndPixels) {
  TempFolder temp("calibration_formats");
  const CalibrationFormat format = GetParam();
  const std::map<CalibrationFormat, std::string> names = {
      {CalibrationFormat::kScanimate, "calibration.yaml"},
      {CalibrationFormat::kPose2Sim, "Calib.toml"},
      {CalibrationFormat::kAnipose, "calibration.toml"},
      {CalibrationFormat::kCaliscope, "camera_array.toml"},
      {CalibrationFormat::kQualisys, "Calib.qca.txt"},
      {CalibrationFormat::kEasyMocap, "easymocap"}};
  const fs::path file = temp / names.at(format);
  const Calibration rig = KnownRig();
  ExportCalibration(file, rig, format);
  if (format != CalibrationFormat::kCaliscope) {
    EXPECT_EQ(DetectFormat(file), format);
  }
  const Calibration back = ImportCalibration(file, format);
  ExpectSamePixels(rig, back, 1e-6);
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& a = rig.cameras[c];
    const Camera& b = back.cameras[c];
    EXPECT_NEAR(a.intrinsics.fx, b.intrinsics.fx, 1e-9);
    EXPECT_NEAR(a.intrinsics.cy, b.intrinsics.cy, 1e-9);
    for (int k = 0; k < 5; ++k)
      EXPECT_NEAR(a.intrinsics.distortion[k], b.intrinsics.distortion[k], 1e-12);
    EXPECT_LT((a.CentreInWorld() - b.CentreInWorld()).norm(), 1e-9);
    EXPECT_LT((a.rotation_cam_from_world - b.rotation_cam_from_world).norm(), 1e-12);
  }
  // Written again, the file is the same: nothing drifts on a second trip.
  const fs::path again = temp / ("again_" + names.at(format));
  ExportCalibration(again, back, format);
  const Calibration third = ImportCalibration(again, format);
  ExpectSamePixels(back, third, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(
    Formats, RoundTrip,
    ::testing::Values(CalibrationFormat::kScanimate, CalibrationFormat::kPose2Sim,
                      CalibrationFormat::kAnipose, CalibrationFormat::kCaliscope,
                      CalibrationFormat::kQualisys, CalibrationFormat::kEasyMocap),
    [](const auto& info) { return std::string(FormatName(info.param)); });

// The conventions themselves, not only the round trip: a point projected by
// OpenCV from what a Pose2Sim file holds (Rodrigues, metres, z up) lands
// where our camera puts it.
TEST(FormatsTest, Pose2SimFileProjectsThroughOpenCvInAZUpWorld) {
  TempFolder temp("calibration_formats");
  const Calibration rig = KnownRig();
  ExportCalibration(temp / "Calib.toml", rig, CalibrationFormat::kPose2Sim);
  std::ifstream in(temp / "Calib.toml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const internal::TomlDocument toml = internal::ParseToml(text, "Calib.toml");
  ASSERT_EQ(toml.tables.size(), 5u);  // root, 3 cameras, metadata
  const internal::TomlTable& cam = toml.tables[2];
  EXPECT_EQ(cam.name, "cam_02");
  auto numbers = [&](const char* key) {
    std::vector<double> out;
    for (const internal::TomlValue& v : cam.Find(key)->items) out.push_back(v.number);
    return out;
  };
  const std::vector<double> r = numbers("rotation"), t = numbers("translation"),
                            d = numbers("distortions");
  cv::Matx33d K;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) K(i, j) = cam.Find("matrix")->items[i].items[j].number;
  }
  for (const Eigen::Vector3d& y_up : WorldPoints()) {
    const cv::Point3d z_up(y_up.x(), -y_up.z(), y_up.y());
    std::vector<cv::Point2d> pixel;
    cv::projectPoints(std::vector<cv::Point3d>{z_up}, r, t, K, d, pixel);
    Eigen::Vector2d ours;
    if (!rig.cameras[1].Project(y_up, &ours)) continue;
    EXPECT_NEAR(pixel[0].x, ours.x(), 1e-6);
    EXPECT_NEAR(pixel[0].y, ours.y(), 1e-6);
  }
}

// The real Qualisys file of the Pose2Sim demo: a camera 1.9 m up, looking
// at the middle of the room, once its z-up millimetres are our y-up metres.
TEST(FormatsTest, PoseToSimDemoQualisysFileGivesCamerasAboveTheFloorLookingIn) {
  const fs::path file = fs::path(SCANIMATE_SHARED_DATA) / "calibration/pose2sim_demo/Calib.qca.txt";
  if (!fs::exists(file)) GTEST_SKIP() << "shared data absent: " << file;
  ASSERT_EQ(DetectFormat(file), CalibrationFormat::kQualisys);
  const Calibration rig = ImportCalibration(file, CalibrationFormat::kQualisys);
  ASSERT_EQ(rig.cameras.size(), 4u);
  EXPECT_EQ(rig.cameras[0].name, "cam01");
  EXPECT_EQ(rig.cameras[0].intrinsics.width, 1088);
  EXPECT_EQ(rig.cameras[0].intrinsics.height, 1920);
  EXPECT_NEAR(rig.cameras[0].intrinsics.fx, 107599.671875 / 64, 1e-9);
  EXPECT_NEAR(rig.cameras[0].intrinsics.cx, 34110.316406 / 64, 1e-9);
  const Eigen::Vector3d centre = rig.cameras[0].CentreInWorld();
  EXPECT_NEAR(centre.x(), 1.4602323709212087, 1e-9);
  EXPECT_NEAR(centre.y(), 1.8965058524092062, 1e-9);  // z up became y up
  EXPECT_NEAR(centre.z(), 1.9091590482454608, 1e-9);  // y became -z
  for (const Camera& camera : rig.cameras) {
    const Eigen::Vector3d c = camera.CentreInWorld();
    EXPECT_GT(c.y(), 1.0) << camera.name;
    // The room's middle (1 m up) is in front of the camera and inside its image.
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(Eigen::Vector3d(0, 1, 0), &pixel)) << camera.name;
    EXPECT_GT(pixel.x(), 0);
    EXPECT_LT(pixel.x(), camera.intrinsics.width);
    EXPECT_GT(pixel.y(), 0);
    EXPECT_LT(pixel.y(), camera.intrinsics.height);
    // Image down is world down.
    EXPECT_LT(camera.rotation_cam_from_world.row(1).y(), -0.5) << camera.name;
  }
}

TEST(FormatsTest, TomlErrorsNameTheLine) {
  auto message = [](const std::string& text) {
    try {
      internal::ParseToml(text, "c.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("[cam_1]\nsize = [1, 2\n\nname = 'x'\n"),
            "c.toml:4: expected ',' or ']' in an array, got 'n'");
  EXPECT_EQ(message("[cam_1]\nsize = [1, 2,\n"), "c.toml:2: unterminated array (no closing ']')");
  EXPECT_EQ(message("[a]\nx = 1\nx = 2\n"), "c.toml:3: key 'x' appears twice in [a]");
  EXPECT_EQ(message("[a]\nx = {y = 1}\n"), "c.toml:2: inline tables are not supported");
  EXPECT_EQ(message("[a]\nx = nan\n"), "c.toml:2: 'nan' is not a finite number");
  EXPECT_EQ(message("[a]\nname = \"open\n"), "c.toml:2: unterminated string");
  EXPECT_EQ(message("[a]\n[a]\n"), "c.toml:2: table [a] appears twice");
  EXPECT_EQ(message("[a]\nx = 1 2\n"),
            "c.toml:2: unexpected '2' after the value (one key = value a line)");
  const internal::TomlDocument ok = internal::ParseToml(
      "# c\n[cam_1] # x\nm = [ [ 1.5, -2e-3,], [ 3, 4_000 ], ]\nb = true\n", "c.toml");
  ASSERT_EQ(ok.tables.size(), 2u);
  const internal::TomlValue* m = ok.tables[1].Find("m");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->items[0].items[1].number, -2e-3);
  EXPECT_EQ(m->items[1].items[1].number, 4000);
  EXPECT_TRUE(ok.tables[1].Find("b")->boolean);
}

TEST(FormatsTest, CalibrationFileErrorsNameTheFileTheCameraAndTheKey) {
  TempFolder temp("calibration_formats");
  auto message = [&](const std::string& name, const std::string& text, CalibrationFormat format) {
    std::ofstream(temp / name) << text;
    try {
      ImportCalibration(temp / name, format);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string file = (temp / "Calib.toml").string();
  EXPECT_EQ(message("Calib.toml", "[cam_01]\nname = \"a\"\nsize = [ 10.0, 10.0,]\n",
                    CalibrationFormat::kPose2Sim),
            file + ":1: [cam_01].matrix: missing");
  EXPECT_EQ(message("Calib.toml",
                    "[cam_01]\nsize = [ 10.5, 10.0,]\nmatrix = [[1,0,0],[0,1,0],[0,0,1]]\n"
                    "distortions = [0,0,0,0]\nrotation = [0,0,0]\ntranslation = [0,0,0]\n",
                    CalibrationFormat::kPose2Sim),
            file + ":2: [cam_01].size[0]: 10.5 is not a whole number of pixels in 1..65536");
  EXPECT_EQ(message("Calib.toml",
                    "[cam_01]\nsize = [ 10, 10]\nmatrix = [[1,0,0],[0,1,0],[0,0,1]]\n"
                    "distortions = [0,0,0]\nrotation = [0,0,0]\ntranslation = [0,0,0]\n",
                    CalibrationFormat::kPose2Sim),
            file + ":4: [cam_01].distortions: holds 3 values, expected 4 to 5");
  const std::string qca = (temp / "bad.qca.txt").string();
  EXPECT_EQ(message("bad.qca.txt",
                    "<calibration>\n<cameras>\n<camera serial='a'>\n</cameras>\n</calibration>\n",
                    CalibrationFormat::kQualisys),
            qca + ":4: </cameras> closes <camera> (opened on line 3)");
  EXPECT_EQ(
      message("bad.qca.txt",
              "<calibration><cameras>\n<camera serial='a'><fov_video left='0' top='0' right='9' "
              "bottom='x'/></camera></cameras></calibration>",
              CalibrationFormat::kQualisys),
      qca + ":2: <fov_video> bottom=\"x\" is not a finite number");
}

TEST(FormatsTest, FormatsAreToldByNameAndUnknownNamesAreRefused) {
  EXPECT_EQ(DetectFormat("x/Calib_board.toml", true), CalibrationFormat::kPose2Sim);
  EXPECT_EQ(DetectFormat("x/calibration.toml", true), CalibrationFormat::kAnipose);
  EXPECT_EQ(DetectFormat("x/intri.yml", true), CalibrationFormat::kEasyMocap);
  EXPECT_EQ(DetectFormat("x/rig.qca.txt", true), CalibrationFormat::kQualisys);
  EXPECT_EQ(DetectFormat("x/calibration.yaml", true), CalibrationFormat::kScanimate);
  EXPECT_THROW(DetectFormat("x/rig.json", true), InputError);
  EXPECT_EQ(ParseFormatName("qualisys", "--from"), CalibrationFormat::kQualisys);
  try {
    ParseFormatName("vicon", "--from");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--from: 'vicon' is not one of scanimate, pose2sim, anipose, caliscope, qualisys, "
              "easymocap");
  }
}

}  // namespace
}  // namespace scanimate::calibration
