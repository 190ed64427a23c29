#include "scanimate/sim/renderer.h"

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/mesh.h"
#include "scanimate/sim/calibration_board.h"
#include "scanimate/sim/rig.h"
#include "scanimate/sim/shapes.h"

namespace scanimate::sim {
namespace {

// A closed tube standing on the floor at the origin (axis +y), subdivided
// once: a few thousand triangles, counter-clockwise seen from outside.
Mesh StandingTube() {
  Mesh tube = LoopSubdivide(MakeTube(0.25, 1.7, 12, 24), 1);
  for (Eigen::Index v = 0; v < tube.V.rows(); ++v) {
    const double x = tube.V(v, 0), y = tube.V(v, 1);
    tube.V(v, 0) = -y;  // rotation by +90 degrees about z: x -> y
    tube.V(v, 1) = x;
  }
  return tube;
}

// A small rig with clearly visible lens distortion, plus a ninth camera (a
// copy of cam0 turned 22 degrees to its left) that sees the performer near
// its image edge, where the distortion is strongest.
Calibration TestRig() {
  RigOptions options;
  options.width = 320;
  options.height = 240;
  options.k1 = -0.15;
  options.k2 = 0.03;
  options.p1 = 0.002;
  options.p2 = -0.001;
  options.k3 = 0.002;
  Calibration rig = MakeRig(options);
  Camera turned = rig.cameras[0];
  turned.name = "cam0_turned";
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(22 * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d centre = turned.CentreInWorld();
  turned.rotation_cam_from_world = turn * turned.rotation_cam_from_world;
  turned.translation_cam_from_world = -turned.rotation_cam_from_world * centre;
  rig.cameras.push_back(turned);
  return rig;
}

// The performer mask by an independent route: cv::projectPoints of the
// vertices, every triangle filled with cv::fillConvexPoly (sub-pixel, 8
// fractional bits).
cv::Mat ProjectedMask(const Camera& camera, const Mesh& mesh) {
  std::vector<cv::Point3d> object;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    object.emplace_back(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
  }
  const CameraIntrinsics& in = camera.intrinsics;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  const cv::Mat distortion(1, 5, CV_64F, const_cast<double*>(in.distortion.data()));
  cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F), rvec;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = camera.rotation_cam_from_world(r, c);
    t.at<double>(r) = camera.translation_cam_from_world(r);
  }
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, t, K, distortion, image);
  cv::Mat mask(in.height, in.width, CV_8UC1, cv::Scalar(0));
  constexpr int kShift = 8;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    cv::Point corners[3];
    for (int k = 0; k < 3; ++k) {
      const cv::Point2d& p = image[mesh.F(f, k)];
      corners[k] = cv::Point(static_cast<int>(std::lround(p.x * (1 << kShift))),
                             static_cast<int>(std::lround(p.y * (1 << kShift))));
    }
    cv::fillConvexPoly(mask, corners, 3, cv::Scalar(255), cv::LINE_8, kShift);
  }
  return mask;
}

// Pixels where the masks differ, away from (more than one pixel from) the
// boundary of `reference`.
int DifferencesAwayFromBoundary(const cv::Mat& reference, const cv::Mat& rendered) {
  cv::Mat difference, dilated, eroded, band;
  cv::bitwise_xor(reference, rendered, difference);
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  cv::dilate(reference, dilated, kernel);
  cv::erode(reference, eroded, kernel);
  cv::subtract(dilated, eroded, band);
  cv::Mat outside;
  cv::bitwise_and(difference, ~band, outside);
  return cv::countNonZero(outside);
}

class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no headless OpenGL here: " << why;
  }
};

TEST_F(RenderTest, SilhouetteMatchesProjectedTrianglesWithDistortion) {
  const Calibration rig = TestRig();
  const Mesh tube = StandingTube();
  ASSERT_GT(tube.F.rows(), 2000);
  StudioRenderer renderer(rig, StudioOptions{});
  renderer.SetPerformer(tube.F, tube.V);
  // Posed: bent, so the silhouette is not symmetric.
  const Vertices posed = SmoothWarp(tube.V, 0.8);
  std::vector<CameraImages> images;
  renderer.Render(posed, FrameConditions{}, &images);
  ASSERT_EQ(images.size(), rig.cameras.size());
  const Mesh posed_mesh{posed, tube.F};
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const CameraImages& view = images[i];
    ASSERT_EQ(view.colour.type(), CV_8UC3);
    ASSERT_EQ(view.silhouette.type(), CV_8UC1);
    ASSERT_EQ(view.colour.size(), cv::Size(320, 240));
    EXPECT_TRUE(view.bayer.empty());
    const cv::Mat expected = ProjectedMask(rig.cameras[i], posed_mesh);
    const int area = cv::countNonZero(expected);
    EXPECT_GT(area, 2000) << rig.cameras[i].name;
    EXPECT_NEAR(cv::countNonZero(view.silhouette), area, 0.05 * area) << rig.cameras[i].name;
    EXPECT_EQ(DifferencesAwayFromBoundary(expected, view.silhouette), 0) << rig.cameras[i].name;
    // Only 0 and 255.
    EXPECT_EQ(cv::countNonZero(view.silhouette == 0) + cv::countNonZero(view.silhouette == 255),
              320 * 240);
  }
  // The distortion matters: without it the masks disagree (the turned
  // camera sees the performer off-centre, pixels away from its pinhole place).
  Camera pinhole = rig.cameras.back();
  pinhole.intrinsics.distortion = {};
  const cv::Mat undistorted = ProjectedMask(pinhole, posed_mesh);
  EXPECT_GT(DifferencesAwayFromBoundary(undistorted, images.back().silhouette), 100);
}

TEST_F(RenderTest, PerformerIsTexturedAndBackgroundPlateIsEmpty) {
  const Calibration rig = TestRig();
  const Mesh tube = StandingTube();
  StudioOptions options;
  options.sensor_noise_sigma = 0;
  StudioRenderer renderer(rig, options);
  renderer.SetPerformer(tube.F, tube.V);
  std::vector<CameraImages> frame, plate;
  renderer.Render(tube.V, FrameConditions{}, &frame);
  renderer.RenderBackground(FrameConditions{}, &plate);
  ASSERT_EQ(plate.size(), rig.cameras.size());
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    EXPECT_EQ(cv::countNonZero(plate[i].silhouette), 0);
    const cv::Mat& mask = frame[i].silhouette;
    // Not a flat colour: clothing texture and shading, without any noise.
    cv::Scalar mean, deviation;
    cv::meanStdDev(frame[i].colour, mean, deviation, mask);
    EXPECT_GT(deviation[0] + deviation[1] + deviation[2], 40) << rig.cameras[i].name;
    // Several distinct colours (skin, shirt, trousers): a hue spread.
    cv::Mat hsv;
    cv::cvtColor(frame[i].colour, hsv, cv::COLOR_BGR2HSV);
    cv::Scalar hue_mean, hue_deviation;
    cv::meanStdDev(hsv, hue_mean, hue_deviation, mask);
    EXPECT_GT(hue_deviation[0], 10) << rig.cameras[i].name;
    // The plate shows the studio where the performer stood, and equals the
    // frame away from the performer and its shadow.
    cv::Mat difference;
    cv::absdiff(frame[i].colour, plate[i].colour, difference);
    cv::Mat grey;
    cv::cvtColor(difference, grey, cv::COLOR_BGR2GRAY);
    EXPECT_GT(cv::mean(grey, mask)[0], 15) << rig.cameras[i].name;
    EXPECT_GT(cv::mean(plate[i].colour)[1], 40);  // the studio is lit
    const int changed = cv::countNonZero(grey > 2);
    EXPECT_LT(changed, 3 * cv::countNonZero(mask)) << rig.cameras[i].name;
  }
}

TEST_F(RenderTest, PerformerCastsAShadowOnTheFloor) {
  const Calibration rig = TestRig();
  const Mesh tube = StandingTube();
  StudioOptions options;
  options.sensor_noise_sigma = 0;
  StudioRenderer renderer(rig, options);
  renderer.SetPerformer(tube.F, tube.V);
  std::vector<CameraImages> frame, plate;
  renderer.Render(tube.V, FrameConditions{}, &frame);
  renderer.RenderBackground(FrameConditions{}, &plate);
  // Where the light ray through the tube's middle hits the floor.
  const Eigen::Vector3d light = options.light_direction.normalized();
  const Eigen::Vector3d middle(0, 1.0, 0);
  const Eigen::Vector3d on_floor = middle - (middle.y() / light.y()) * light;
  // The pixel of `world` in view i, where it is in the image and not behind
  // the performer.
  auto visible_floor_pixel = [&](std::size_t i, const Eigen::Vector3d& world, cv::Point* p) {
    Eigen::Vector2d pixel;
    if (!rig.cameras[i].Project(world, &pixel)) return false;
    *p = cv::Point(static_cast<int>(std::lround(pixel.x())),
                   static_cast<int>(std::lround(pixel.y())));
    return cv::Rect(0, 0, 320, 240).contains(*p) && frame[i].silhouette.at<uint8_t>(*p) == 0;
  };
  int checked = 0;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    cv::Point p;
    if (!visible_floor_pixel(i, on_floor, &p)) continue;
    const cv::Vec3b shadowed = frame[i].colour.at<cv::Vec3b>(p);
    const cv::Vec3b lit = plate[i].colour.at<cv::Vec3b>(p);
    EXPECT_LT(shadowed[1], 0.75 * lit[1]) << rig.cameras[i].name;
    ++checked;
  }
  EXPECT_GE(checked, 3);
  // On the floor as far from the tube on the side of the light: no shadow,
  // the same as the empty studio.
  const Eigen::Vector3d toward_light(-on_floor.x(), 0, -on_floor.z());
  int unshadowed = 0;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    cv::Point p;
    if (!visible_floor_pixel(i, toward_light, &p)) continue;
    const cv::Vec3b colour = frame[i].colour.at<cv::Vec3b>(p),
                    empty = plate[i].colour.at<cv::Vec3b>(p);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(colour[c], empty[c], 1) << rig.cameras[i].name;
    ++unshadowed;
  }
  EXPECT_GE(unshadowed, 3);
}

TEST_F(RenderTest, NoiseFollowsTheSeedAndLightGainChangesBrightness) {
  const Calibration rig = TestRig();
  const Mesh tube = StandingTube();
  StudioRenderer renderer(rig, StudioOptions{});  // sensor_noise_sigma 2
  renderer.SetPerformer(tube.F, tube.V);
  std::vector<CameraImages> a, b, c, bright;
  renderer.Render(tube.V, FrameConditions{1.0, 1}, &a);
  renderer.Render(tube.V, FrameConditions{1.0, 2}, &b);
  renderer.Render(tube.V, FrameConditions{1.0, 1}, &c);
  renderer.Render(tube.V, FrameConditions{1.3, 1}, &bright);
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    cv::Mat same;
    cv::absdiff(a[i].colour, c[i].colour, same);
    EXPECT_EQ(cv::countNonZero(same.reshape(1)), 0) << "same seed, same image";
    cv::Mat da, db, difference;
    a[i].colour.convertTo(da, CV_32F);
    b[i].colour.convertTo(db, CV_32F);
    difference = da - db;
    cv::Scalar mean, deviation;
    cv::meanStdDev(difference.reshape(1), mean, deviation);
    // Two independent draws of sigma 2: the difference has sigma 2 sqrt 2.
    EXPECT_GT(deviation[0], 2.0) << rig.cameras[i].name;
    EXPECT_LT(deviation[0], 4.0) << rig.cameras[i].name;
    EXPECT_NEAR(mean[0], 0, 0.2);
    EXPECT_EQ(cv::countNonZero(a[i].silhouette != b[i].silhouette), 0) << "noise-free masks";
    // Brighter by about the gain where nothing saturates.
    cv::Mat grey_a, grey_bright;
    cv::cvtColor(a[i].colour, grey_a, cv::COLOR_BGR2GRAY);
    cv::cvtColor(bright[i].colour, grey_bright, cv::COLOR_BGR2GRAY);
    const cv::Mat unsaturated = grey_a < 150;
    const double ratio = cv::mean(grey_bright, unsaturated)[0] / cv::mean(grey_a, unsaturated)[0];
    EXPECT_GT(ratio, 1.22) << rig.cameras[i].name;
    EXPECT_LT(ratio, 1.38) << rig.cameras[i].name;
  }
}

TEST_F(RenderTest, BayerMosaicSamplesTheColourImage) {
  const Calibration rig = TestRig();
  const Mesh tube = StandingTube();
  StudioOptions options;
  options.bayer = true;
  StudioRenderer renderer(rig, options);
  renderer.SetPerformer(tube.F, tube.V);
  std::vector<CameraImages> images;
  renderer.Render(tube.V, FrameConditions{}, &images);
  for (const CameraImages& view : images) {
    ASSERT_EQ(view.bayer.type(), CV_8UC1);
    ASSERT_EQ(view.bayer.size(), view.colour.size());
    int mismatches = 0;
    for (int y = 0; y < view.bayer.rows; ++y) {
      for (int x = 0; x < view.bayer.cols; ++x) {
        // BGGR: (even, even) blue, (odd, odd) red, green elsewhere.
        const int channel = (y % 2 == 0 && x % 2 == 0) ? 0 : (y % 2 == 1 && x % 2 == 1) ? 2 : 1;
        mismatches += view.bayer.at<uint8_t>(y, x) != view.colour.at<cv::Vec3b>(y, x)[channel];
      }
    }
    EXPECT_EQ(mismatches, 0);
    // And OpenCV's BGGR demosaic gets close to the colour image.
    cv::Mat demosaiced;
    cv::cvtColor(view.bayer, demosaiced, cv::COLOR_BayerRG2BGR);  // OpenCV names BGGR "RG"
    cv::Mat difference;
    cv::absdiff(demosaiced, view.colour, difference);
    EXPECT_LT(cv::mean(difference)[1], 12);
  }
}

TEST_F(RenderTest, PropIsVisibleWhereItProjects) {
  const Calibration rig = TestRig();
  StudioOptions options;
  options.sensor_noise_sigma = 0;
  StudioRenderer renderer(rig, options);
  CheckerboardOptions board_options;
  board_options.squares_x = 5;
  board_options.squares_y = 4;
  board_options.square_length_m = 0.12;
  const BoardProp board = MakeCheckerboard(board_options);
  const int prop = renderer.AddProp(board.mesh, board.uv, board.texture_bgr);
  // Upright in front of cam0 (at +z), printed face towards it, centre at
  // (0, 1.2, 1): board x -> world +x, board y (down the print) -> world -y,
  // so board z (into the board) -> world -z.
  Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
  world_from_board.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  world_from_board.translation() =
      Eigen::Vector3d(-board.width_m / 2, 1.2 + board.height_m / 2, 1.0);
  std::vector<CameraImages> hidden, shown;
  renderer.SetPropPose(prop, world_from_board, false);
  renderer.Render(Vertices(), FrameConditions{}, &hidden);
  renderer.SetPropPose(prop, world_from_board, true);
  renderer.Render(Vertices(), FrameConditions{}, &shown);
  const Camera& camera = rig.cameras[0];
  EXPECT_EQ(cv::countNonZero(shown[0].silhouette), 0) << "a prop is not the performer";
  // Each square's centre: black squares dark, white squares bright.
  const double s = board_options.square_length_m;
  const double margin = (board.width_m - 5 * s) / 2;
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector3d in_board(margin + (i + 0.5) * s, margin + (j + 0.5) * s, 0);
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(world_from_board * in_board, &pixel));
      const cv::Point p(static_cast<int>(std::lround(pixel.x())),
                        static_cast<int>(std::lround(pixel.y())));
      cv::Mat grey;
      cv::cvtColor(shown[0].colour, grey, cv::COLOR_BGR2GRAY);
      const int value = grey.at<uint8_t>(p);
      if ((i + j) % 2 == 0) {
        EXPECT_LT(value, 40) << i << "," << j;
      } else {
        EXPECT_GT(value, 120) << i << "," << j;
      }
    }
  }
  // The inner corners found by OpenCV where Camera::Project puts them.
  cv::Mat grey;
  cv::cvtColor(shown[0].colour, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> found;
  ASSERT_TRUE(cv::findChessboardCorners(grey, cv::Size(4, 3), found));
  cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
  for (const Eigen::Vector3d& corner : board.corners) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(world_from_board * corner, &pixel));
    double nearest = 1e9;
    for (const cv::Point2f& f : found)
      nearest = std::min(nearest, std::hypot(f.x - pixel.x(), f.y - pixel.y()));
    EXPECT_LT(nearest, 0.5);
  }
  // Hidden, the studio shows there.
  cv::Mat difference;
  cv::absdiff(shown[0].colour, hidden[0].colour, difference);
  EXPECT_GT(cv::countNonZero(difference.reshape(1) > 30), 500);
}

TEST_F(RenderTest, OnlyFrontFacesOfThePerformerAreDrawn) {
  RigOptions options;
  options.num_cameras = 1;
  options.width = 160;
  options.height = 120;
  const Calibration rig = MakeRig(options);  // cam0 on +z looking along -z
  StudioRenderer renderer(rig, StudioOptions{});
  Vertices V(3, 3);
  V << -0.5, 0.5, 0, 0.5, 0.5, 0, 0, 1.5, 0;
  Triangles facing(1, 3), away(1, 3);
  facing << 0, 1, 2;  // counter-clockwise seen from +z: faces cam0
  away << 0, 2, 1;
  std::vector<CameraImages> images;
  renderer.SetPerformer(facing, V);
  renderer.Render(V, FrameConditions{}, &images);
  EXPECT_GT(cv::countNonZero(images[0].silhouette), 200);
  renderer.SetPerformer(away, V);
  renderer.Render(V, FrameConditions{}, &images);
  EXPECT_EQ(cv::countNonZero(images[0].silhouette), 0);
}

// Culling the triangles that hold no sample centre (most of a fine mesh's,
// at this resolution) changes no pixel of any view, shadows included.
TEST_F(RenderTest, CullingSmallTrianglesChangesNoPixel) {
  const Calibration rig = TestRig();
  Mesh tube = LoopSubdivide(StandingTube(), 2);  // sub-pixel triangles at 320x240
  ASSERT_GT(tube.F.rows(), 39000);
  const Vertices posed = SmoothWarp(tube.V, 0.8);
  StudioOptions options;
  options.sensor_noise_sigma = 0;
  std::vector<CameraImages> culled, all;
  {
    StudioRenderer renderer(rig, options);
    renderer.SetPerformer(tube.F, tube.V);
    renderer.Render(posed, FrameConditions{}, &culled);
  }
  options.cull_small_triangles = false;
  {
    StudioRenderer renderer(rig, options);
    renderer.SetPerformer(tube.F, tube.V);
    renderer.Render(posed, FrameConditions{}, &all);
  }
  ASSERT_EQ(culled.size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_GT(cv::countNonZero(all[i].silhouette), 2000) << rig.cameras[i].name;
    EXPECT_EQ(cv::countNonZero(culled[i].silhouette != all[i].silhouette), 0)
        << rig.cameras[i].name;
    cv::Mat difference;
    cv::absdiff(culled[i].colour, all[i].colour, difference);
    EXPECT_EQ(cv::countNonZero(difference.reshape(1)), 0) << rig.cameras[i].name;
  }
}

TEST_F(RenderTest, BadInputIsRejected) {
  const Calibration rig = TestRig();
  StudioOptions options;
  options.sensor_noise_sigma = -1;
  EXPECT_THROW(StudioRenderer(rig, options), std::invalid_argument);
  EXPECT_THROW(StudioRenderer(Calibration{}, StudioOptions{}), std::invalid_argument);
  StudioRenderer renderer(rig, StudioOptions{});
  const Mesh tube = StandingTube();
  renderer.SetPerformer(tube.F, tube.V);
  std::vector<CameraImages> images;
  EXPECT_THROW(renderer.Render(tube.V.topRows(10), FrameConditions{}, &images),
               std::invalid_argument);
  EXPECT_THROW(renderer.Render(tube.V, FrameConditions{0.0, 0}, &images), std::invalid_argument);
  EXPECT_THROW(renderer.SetPropPose(3, Eigen::Isometry3d::Identity(), true), std::out_of_range);
  // Movable: the moved-to renderer still renders.
  StudioRenderer moved = std::move(renderer);
  moved.Render(tube.V, FrameConditions{}, &images);
  EXPECT_EQ(images.size(), rig.cameras.size());
}

}  // namespace
}  // namespace scanimate::sim
