#include "scanimate/sim/rig.h"

#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Dense>

namespace scanimate::sim {
namespace {

TEST(RigTest, CamerasOnTheCircleLookAtTheVolumeCentre) {
  RigOptions options;
  const Calibration rig = MakeRig(options);
  ASSERT_EQ(rig.cameras.size(), 8u);
  const Eigen::Vector3d target(0, options.look_at_height_m, 0);
  for (int i = 0; i < 8; ++i) {
    const Camera& camera = rig.cameras[i];
    EXPECT_EQ(camera.name, "cam" + std::to_string(i));
    EXPECT_EQ(camera.intrinsics.width, 640);
    EXPECT_EQ(camera.intrinsics.height, 480);
    const Eigen::Vector3d centre = camera.CentreInWorld();
    EXPECT_NEAR(std::hypot(centre.x(), centre.z()), options.radius_m, 1e-9);
    EXPECT_NEAR(centre.y(), options.camera_height_m, 1e-9);
    // Evenly spaced, counter-clockwise seen from above, cam0 on +z.
    const double azimuth = std::atan2(centre.x(), centre.z());
    const double expected = 2 * std::numbers::pi * i / 8;
    EXPECT_NEAR(std::remainder(azimuth - expected, 2 * std::numbers::pi), 0, 1e-9);
    // The volume centre is on the optical axis: the image centre.
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(target, &pixel));
    EXPECT_NEAR(pixel.x(), (camera.intrinsics.width - 1) / 2.0, 1e-6);
    EXPECT_NEAR(pixel.y(), (camera.intrinsics.height - 1) / 2.0, 1e-6);
    // Upright: world up is image up (negative v) and the image x axis is horizontal.
    Eigen::Vector2d above;
    ASSERT_TRUE(camera.Project(target + Eigen::Vector3d(0, 0.5, 0), &above));
    EXPECT_LT(above.y(), pixel.y() - 50);
    EXPECT_NEAR(above.x(), pixel.x(), 0.01);  // only tangential distortion moves it
    EXPECT_NEAR(camera.rotation_cam_from_world.row(0).y(), 0, 1e-12);
    EXPECT_NEAR(camera.rotation_cam_from_world.determinant(), 1, 1e-12);
    // The horizontal field of view.
    const double fov = 2 * std::atan(0.5 * camera.intrinsics.width / camera.intrinsics.fx);
    EXPECT_NEAR(fov * 180 / std::numbers::pi, options.horizontal_fov_deg, 1e-9);
    EXPECT_EQ(camera.intrinsics.distortion[0], options.k1);
  }
  // cam0 looks at the performer's front, along -z: world +x is to the image right.
  Eigen::Vector2d left, middle;
  ASSERT_TRUE(rig.cameras[0].Project(target + Eigen::Vector3d(0.3, 0, 0), &left));
  ASSERT_TRUE(rig.cameras[0].Project(target, &middle));
  EXPECT_GT(left.x(), middle.x());
}

TEST(RigTest, WholePerformerVolumeIsInEveryView) {
  const Calibration rig = MakeRig(RigOptions{});
  for (const Camera& camera : rig.cameras) {
    for (double y : {0.0, 1.9}) {
      for (double x : {-0.6, 0.6}) {
        for (double z : {-0.6, 0.6}) {
          Eigen::Vector2d pixel;
          ASSERT_TRUE(camera.Project(Eigen::Vector3d(x, y, z), &pixel));
          EXPECT_GT(pixel.x(), 0);
          EXPECT_LT(pixel.x(), camera.intrinsics.width - 1);
          EXPECT_GT(pixel.y(), 0);
          EXPECT_LT(pixel.y(), camera.intrinsics.height - 1);
        }
      }
    }
  }
}

TEST(RigTest, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(RigOptions{}.IsValid(&why)) << why;
  RigOptions options;
  options.width = 4000;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("image size"), std::string::npos) << why;
  options = RigOptions{};
  options.width = 1920;
  options.height = 1200;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.num_cameras = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THROW(MakeRig(options), std::invalid_argument);
  options = RigOptions{};
  options.k1 = -0.9;  // folds over inside the image
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("folds"), std::string::npos) << why;
}

}  // namespace
}  // namespace scanimate::sim
