#include "retarget_picture.h"

#include <algorithm>
#include <fstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/sim/renderer.h"

namespace scanimate::retarget::bench {
namespace {

constexpr int kPanelWidth = 360;
constexpr int kPanelHeight = 500;
constexpr int kCaptionHeight = 28;
constexpr double kCameraDistanceM = 3.4;
constexpr double kCameraHeightM = 0.95;
constexpr double kVerticalFovHalfTan = 0.34;  // about 2.3 m of height at the performer

// The horizontal direction across the stride: the minor axis of the lower
// legs' spread (the feet are apart along the walking direction), so the
// camera sees the stride from the side.
Eigen::Vector2d AcrossStride(const Vertices& truth) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  int count = 0;
  for (Eigen::Index v = 0; v < truth.rows(); ++v) {
    if (truth(v, 1) > 0.5) continue;
    mean += Eigen::Vector2d(truth(v, 0), truth(v, 2));
    ++count;
  }
  if (count < 3) return Eigen::Vector2d::UnitX();
  mean /= count;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (Eigen::Index v = 0; v < truth.rows(); ++v) {
    if (truth(v, 1) > 0.5) continue;
    const Eigen::Vector2d d = Eigen::Vector2d(truth(v, 0), truth(v, 2)) - mean;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  Eigen::Vector2d minor = solver.eigenvectors().col(0);  // smallest eigenvalue first
  if (minor.x() < 0) minor = -minor;                     // from the +x side where there is a choice
  return minor.normalized();
}

// A pinhole camera at `centre` looking along `forward` (horizontal), y up.
Camera SideCamera(const Eigen::Vector3d& centre, const Eigen::Vector3d& forward) {
  Camera camera;
  camera.name = "picture";
  camera.intrinsics.width = kPanelWidth;
  camera.intrinsics.height = kPanelHeight;
  camera.intrinsics.fy = 0.5 * kPanelHeight / kVerticalFovHalfTan;
  camera.intrinsics.fx = camera.intrinsics.fy;
  camera.intrinsics.cx = 0.5 * (kPanelWidth - 1);
  camera.intrinsics.cy = 0.5 * (kPanelHeight - 1);
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d y(0, -1, 0);  // image down is world down
  const Eigen::Vector3d x = y.cross(z);
  camera.rotation_cam_from_world.row(0) = x.transpose();
  camera.rotation_cam_from_world.row(1) = y.transpose();
  camera.rotation_cam_from_world.row(2) = z.transpose();
  camera.translation_cam_from_world = -camera.rotation_cam_from_world * centre;
  return camera;
}

}  // namespace

void WritePicture(const Mesh& rest, const std::vector<PicturePanel>& panels,
                  const std::filesystem::path& path) {
  if (panels.empty()) throw std::invalid_argument("WritePicture: no panels");
  const Vertices& truth = panels.back().posed;
  Eigen::RowVector3d shift = -truth.colwise().mean();
  shift.y() = 0;  // the floor stays at y = 0
  Vertices shifted_truth = truth.rowwise() + shift;
  const Eigen::Vector2d across = AcrossStride(shifted_truth);
  const Eigen::Vector3d centre(kCameraDistanceM * across.x(), kCameraHeightM,
                               kCameraDistanceM * across.y());
  const Eigen::Vector3d forward(-across.x(), 0, -across.y());

  Calibration rig;
  rig.cameras.push_back(SideCamera(centre, forward));
  sim::StudioOptions studio;
  studio.sensor_noise_sigma = 0;  // a picture, not footage
  sim::StudioRenderer renderer(rig, studio);
  renderer.SetPerformer(rest.F, rest.V);

  // The truth's outline over every panel, so that where each method leaves
  // the limbs reads at a glance.
  std::vector<sim::CameraImages> images;
  renderer.Render(truth.rowwise() + shift, {}, &images);
  std::vector<std::vector<cv::Point>> truth_outline;
  cv::findContours(images.at(0).silhouette, truth_outline, cv::RETR_EXTERNAL,
                   cv::CHAIN_APPROX_NONE);

  std::vector<cv::Mat> columns;
  for (std::size_t p = 0; p < panels.size(); ++p) {
    renderer.Render(panels[p].posed.rowwise() + shift, {}, &images);
    cv::Mat column(kPanelHeight + kCaptionHeight, kPanelWidth, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::Mat view = column(cv::Rect(0, kCaptionHeight, kPanelWidth, kPanelHeight));
    images.at(0).colour.copyTo(view);
    if (p + 1 < panels.size())
      cv::drawContours(view, truth_outline, -1, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    int baseline = 0;
    const cv::Size size =
        cv::getTextSize(panels[p].caption, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline);
    cv::putText(column, panels[p].caption,
                cv::Point(std::max(2, (kPanelWidth - size.width) / 2), kCaptionHeight - 9),
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    columns.push_back(column);
  }
  cv::Mat picture;
  cv::hconcat(columns, picture);
  const std::vector<std::uint8_t> jpeg = EncodeJpeg(picture, 88);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(jpeg.data()), static_cast<std::streamsize>(jpeg.size()));
  if (!out) throw std::runtime_error(path.string() + ": cannot write the picture");
}

}  // namespace scanimate::retarget::bench
