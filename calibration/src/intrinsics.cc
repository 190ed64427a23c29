#include "scanimate/calibration/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "stats.h"

namespace scanimate::calibration {
namespace {

constexpr int kGridX = 8, kGridY = 6;

// The coverage grid's cell of an image point.
int CellOf(double x, double y, cv::Size image_size) {
  const int gx = std::clamp(static_cast<int>(x * kGridX / image_size.width), 0, kGridX - 1);
  const int gy = std::clamp(static_cast<int>(y * kGridY / image_size.height), 0, kGridY - 1);
  return gy * kGridX + gx;
}

Eigen::Isometry3d ToIsometry(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = r.at<double>(i, j);
    pose.translation()[i] = tvec.at<double>(i);
  }
  return pose;
}

struct Fit {
  CameraIntrinsics intrinsics;
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<std::vector<double>> errors;  // per view, per corner
};

Fit FitOnce(cv::Size size, const std::vector<std::vector<cv::Point3f>>& object,
            const std::vector<std::vector<cv::Point2f>>& image, const IntrinsicsOptions& options) {
  Fit fit;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), d = cv::Mat::zeros(1, 5, CV_64F);
  int flags = 0;
  if (!options.fit_k3) flags |= cv::CALIB_FIX_K3;
  if (!options.fit_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::calibrateCamera(
      object, image, size, K, d, fit.rvecs, fit.tvecs, flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  fit.intrinsics.width = size.width;
  fit.intrinsics.height = size.height;
  fit.intrinsics.fx = K.at<double>(0, 0);
  fit.intrinsics.fy = K.at<double>(1, 1);
  fit.intrinsics.cx = K.at<double>(0, 2);
  fit.intrinsics.cy = K.at<double>(1, 2);
  for (int k = 0; k < 5; ++k) fit.intrinsics.distortion[k] = d.at<double>(k);
  for (std::size_t v = 0; v < object.size(); ++v) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object[v], fit.rvecs[v], fit.tvecs[v], K, d, projected);
    std::vector<double> e;
    for (std::size_t k = 0; k < projected.size(); ++k) {
      e.push_back(std::hypot(projected[k].x - image[v][k].x, projected[k].y - image[v][k].y));
    }
    fit.errors.push_back(std::move(e));
  }
  return fit;
}

std::string Region(int gx, int gy) {
  static const char* const kRows[] = {"top", "middle", "bottom"};
  static const char* const kCols[] = {"left", "centre", "right"};
  const int row = gy * 3 / kGridY, col = gx * 3 / kGridX;
  return std::string(kRows[row]) + " " + kCols[col];
}

}  // namespace

bool IntrinsicsOptions::IsValid(std::string* why) const {
  if (min_views < 3) {
    if (why) *why = "IntrinsicsOptions: min_views must be at least 3";
    return false;
  }
  if (!(outlier_view_px > 0)) {
    if (why) *why = "IntrinsicsOptions: outlier_view_px must be positive";
    return false;
  }
  return true;
}

IntrinsicsResult CalibrateIntrinsics(const std::string& camera, cv::Size image_size,
                                     const std::vector<BoardView>& views, const BoardSpec& board,
                                     const IntrinsicsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (!board.IsValid(&why)) throw InputError(why);
  IntrinsicsResult result;
  result.camera = camera;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  std::vector<std::size_t> used;
  std::string refused;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const BoardDetection& d = views[v].detection;
    ViewError view;
    view.label = views[v].label;
    view.corners = static_cast<int>(d.pixels.size());
    if (!d.accepted) {
      view.reason = d.reason;
      if (refused.size() < 600) refused += "; " + views[v].label + ": " + d.reason;
    } else if (d.pixels.size() < 6) {
      view.reason = "too few corners (" + std::to_string(d.pixels.size()) + ")";
    } else {
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> i;
      for (std::size_t k = 0; k < d.ids.size(); ++k) {
        const Eigen::Vector3d& c = board.corners[static_cast<std::size_t>(d.ids[k])];
        o.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()),
                       static_cast<float>(c.z()));
        i.emplace_back(static_cast<float>(d.pixels[k].x()), static_cast<float>(d.pixels[k].y()));
      }
      object.push_back(std::move(o));
      image.push_back(std::move(i));
      used.push_back(v);
      view.used = true;
    }
    result.views.push_back(std::move(view));
  }
  if (static_cast<int>(used.size()) < options.min_views) {
    throw InputError("camera '" + camera + "': " + std::to_string(used.size()) +
                     " usable board views of " + std::to_string(views.size()) + " (needs " +
                     std::to_string(options.min_views) + ")" + refused);
  }
  Fit fit = FitOnce(image_size, object, image, options);
  // Views far off the fit (a wrong detection) are dropped, and the fit redone.
  std::vector<std::size_t> keep;
  for (std::size_t v = 0; v < used.size(); ++v) {
    if (internal::Mean(fit.errors[v]) <= options.outlier_view_px) keep.push_back(v);
  }
  if (keep.size() < used.size() && static_cast<int>(keep.size()) >= options.min_views) {
    std::vector<std::vector<cv::Point3f>> o;
    std::vector<std::vector<cv::Point2f>> i;
    std::vector<std::size_t> u;
    for (std::size_t v = 0; v < used.size(); ++v) {
      if (std::find(keep.begin(), keep.end(), v) == keep.end()) {
        ViewError& view = result.views[used[v]];
        view.used = false;
        char text[96];
        std::snprintf(text, sizeof text, "outlier: mean error %.2f px (at most %.2f)",
                      internal::Mean(fit.errors[v]), options.outlier_view_px);
        view.reason = text;
        view.mean_px = internal::Mean(fit.errors[v]);
        continue;
      }
      o.push_back(object[v]);
      i.push_back(image[v]);
      u.push_back(used[v]);
    }
    object = std::move(o);
    image = std::move(i);
    used = std::move(u);
    fit = FitOnce(image_size, object, image, options);
  }
  result.intrinsics = fit.intrinsics;
  result.used = used;
  std::vector<double> all;
  std::vector<int> cells(kGridX * kGridY, 0);
  for (std::size_t v = 0; v < used.size(); ++v) {
    ViewError& view = result.views[used[v]];
    view.mean_px = internal::Mean(fit.errors[v]);
    view.p95_px = internal::Percentile(fit.errors[v], 0.95);
    all.insert(all.end(), fit.errors[v].begin(), fit.errors[v].end());
    result.cam_from_board.push_back(ToIsometry(fit.rvecs[v], fit.tvecs[v]));
    for (const cv::Point2f& p : image[v]) ++cells[CellOf(p.x, p.y, image_size)];
  }
  double sum_squares = 0;
  for (double e : all) sum_squares += e * e;
  result.rms_px = std::sqrt(sum_squares / static_cast<double>(all.size()));
  result.mean_px = internal::Mean(all);
  result.p95_px = internal::Percentile(all, 0.95);
  result.coverage_cells = kGridX * kGridY;
  std::vector<std::string> empty;
  for (int gy = 0; gy < kGridY; ++gy) {
    for (int gx = 0; gx < kGridX; ++gx) {
      if (cells[gy * kGridX + gx] > 0) {
        ++result.covered_cells;
        continue;
      }
      const std::string region = Region(gx, gy);
      if (std::find(empty.begin(), empty.end(), region) == empty.end()) empty.push_back(region);
    }
  }
  for (const std::string& region : empty) {
    result.empty_regions += (result.empty_regions.empty() ? "" : ", ") + region;
  }
  return result;
}

std::vector<std::size_t> ChooseIntrinsicViews(const std::vector<BoardView>& views,
                                              cv::Size image_size, std::size_t count) {
  std::vector<std::size_t> accepted;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (views[v].detection.accepted) accepted.push_back(v);
  }
  if (accepted.size() <= count) return accepted;
  // Greedy: each corner is worth 1 / (1 + corners already chosen in its
  // cell), so views reaching the image's empty regions come first; ties go
  // to the earlier view.
  std::vector<int> cells(kGridX * kGridY, 0);
  std::vector<bool> taken(accepted.size(), false);
  std::vector<std::size_t> chosen;
  while (chosen.size() < count) {
    double best_gain = -1;
    std::size_t best = 0;
    for (std::size_t a = 0; a < accepted.size(); ++a) {
      if (taken[a]) continue;
      double gain = 0;
      for (const Eigen::Vector2d& p : views[accepted[a]].detection.pixels)
        gain += 1.0 / (1 + cells[CellOf(p.x(), p.y(), image_size)]);
      if (gain > best_gain) {
        best_gain = gain;
        best = a;
      }
    }
    taken[best] = true;
    chosen.push_back(accepted[best]);
    for (const Eigen::Vector2d& p : views[accepted[best]].detection.pixels)
      ++cells[CellOf(p.x(), p.y(), image_size)];
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

void WriteCoveragePng(const std::filesystem::path& file, cv::Size image_size,
                      const std::vector<BoardView>& views, const IntrinsicsResult& result) {
  const double scale = 640.0 / std::max(image_size.width, image_size.height);
  const cv::Size size(std::max(1, static_cast<int>(image_size.width * scale)),
                      std::max(1, static_cast<int>(image_size.height * scale)));
  std::vector<int> cells(kGridX * kGridY, 0);
  std::vector<cv::Point> points;
  for (std::size_t v : result.used) {
    for (const Eigen::Vector2d& p : views[v].detection.pixels) {
      ++cells[CellOf(p.x(), p.y(), image_size)];
      points.emplace_back(static_cast<int>(p.x() * scale), static_cast<int>(p.y() * scale));
    }
  }
  const int most = std::max(1, *std::max_element(cells.begin(), cells.end()));
  cv::Mat canvas(size, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int gy = 0; gy < kGridY; ++gy) {
    for (int gx = 0; gx < kGridX; ++gx) {
      const cv::Rect cell(gx * size.width / kGridX, gy * size.height / kGridY, size.width / kGridX,
                          size.height / kGridY);
      const int n = cells[gy * kGridX + gx];
      const double share = static_cast<double>(n) / most;
      const cv::Scalar colour =
          n == 0 ? cv::Scalar(90, 90, 230)
                 : cv::Scalar(255 - 155 * share, 255 - 40 * share, 255 - 155 * share);
      cv::rectangle(canvas, cell, colour, cv::FILLED);
      cv::rectangle(canvas, cell, cv::Scalar(160, 160, 160), 1);
    }
  }
  for (const cv::Point& p : points) cv::circle(canvas, p, 1, cv::Scalar(0, 0, 0), cv::FILLED);
  char text[160];
  std::snprintf(text, sizeof text, "%s: %zu views, %d/%d cells, rms %.2f px", result.camera.c_str(),
                result.used.size(), result.covered_cells, result.coverage_cells, result.rms_px);
  cv::putText(canvas, text, cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  WriteImageFile(file, canvas);
}

}  // namespace scanimate::calibration
