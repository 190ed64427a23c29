#include "scanimate/acquisition/silhouette.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "scanimate/core/error.h"

namespace scanimate::acquisition {

namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

bool OddKernel(int k, int max) { return k == 0 || k == 1 || (k % 2 == 1 && k <= max && k > 0); }

int ExpectedType(PixelFormat format) { return format == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1; }

// The image as BGR8 (debayered / grey expanded into `scratch` as needed).
const cv::Mat& AsBgr(const cv::Mat& image, PixelFormat format, cv::Mat* scratch) {
  switch (format) {
    case PixelFormat::kBgr8:
      return image;
    case PixelFormat::kBayerBggr8:
      // The sim and core/session.h's kBayerBggr8: even rows B G, odd rows G R,
      // which OpenCV names BayerRG (after the second row's second pixel).
      cv::cvtColor(image, *scratch, cv::COLOR_BayerRG2BGR);
      return *scratch;
    case PixelFormat::kMono8:
      cv::cvtColor(image, *scratch, cv::COLOR_GRAY2BGR);
      return *scratch;
  }
  throw std::logic_error("unknown pixel format");
}

// Bins of the frame/plate brightness ratio histogram used for the gain.
constexpr int kGainBins = 512;
constexpr double kGainMax = 4.0;
// Plate pixels darker than this (sum of B, G, R levels) say little about
// the gain and are not sampled.
constexpr float kGainMinPlateSum = 60.f;
// History of the KNN subtractor trained on the plate alone.
constexpr int kKnnHistory = 12;

}  // namespace

bool SilhouetteOptions::IsValid(std::string* why) const {
  if (method != SilhouetteMethod::kChromaticity && method != SilhouetteMethod::kMog2 &&
      method != SilhouetteMethod::kKnn)
    return Fail(why, "method: unknown");
  if (pixel_format != PixelFormat::kBgr8 && pixel_format != PixelFormat::kBayerBggr8 &&
      pixel_format != PixelFormat::kMono8)
    return Fail(why, "pixel_format: unknown");
  if (!(brightness_lower > 0 && brightness_lower <= 1))
    return Fail(why, "brightness_lower must be in (0, 1]");
  if (!(brightness_upper >= 1 && std::isfinite(brightness_upper)))
    return Fail(why, "brightness_upper must be finite and >= 1");
  if (!(chroma_abs_threshold > 0 && std::isfinite(chroma_abs_threshold)))
    return Fail(why, "chroma_abs_threshold must be finite and > 0");
  if (!(chroma_rel_threshold >= 0 && std::isfinite(chroma_rel_threshold)))
    return Fail(why, "chroma_rel_threshold must be finite and >= 0");
  if (!(subtractor_threshold >= 0 && std::isfinite(subtractor_threshold)))
    return Fail(why, "subtractor_threshold must be finite and >= 0");
  if (!(subtractor_shadow_tau > 0 && subtractor_shadow_tau <= 1))
    return Fail(why, "subtractor_shadow_tau must be in (0, 1]");
  if (!(subtractor_learning_rate >= 0 && subtractor_learning_rate <= 1))
    return Fail(why, "subtractor_learning_rate must be in [0, 1]");
  if (gain_sample_step < 1) return Fail(why, "gain_sample_step must be >= 1");
  if (!(min_gain >= 0 && min_gain < 1)) return Fail(why, "min_gain must be in [0, 1)");
  if (!OddKernel(prefilter_kernel, 7))
    return Fail(why, "prefilter_kernel must be 0 or odd in 1..7");
  if (!OddKernel(median_kernel, 7)) return Fail(why, "median_kernel must be 0 or odd in 1..7");
  if (!OddKernel(open_kernel, 15)) return Fail(why, "open_kernel must be 0 or odd in 1..15");
  if (!OddKernel(close_kernel, 31)) return Fail(why, "close_kernel must be 0 or odd in 1..31");
  if (!(min_component_area_fraction >= 0 && min_component_area_fraction < 1))
    return Fail(why, "min_component_area_fraction must be in [0, 1)");
  if (!(max_hole_area_fraction >= 0 && max_hole_area_fraction < 1))
    return Fail(why, "max_hole_area_fraction must be in [0, 1)");
  return true;
}

struct SilhouetteExtractor::Impl {
  SilhouetteOptions options;
  cv::Size size;
  // The plate as float B, G, R and 1 / (E . E), 4 floats per pixel, rows x cols.
  cv::Mat plate;  // CV_32FC4
  // The same as planes for the SIMD classifier: row 4 y + k holds channel k
  // (B, G, R, 1 / (E . E)) of image row y; CV_32FC1, 4 rows x cols.
  cv::Mat planar;
  cv::Ptr<cv::BackgroundSubtractor> subtractor;
  // Scratch, kept between frames.
  cv::Mat bgr, filtered, vote_sum, interior, compensated, cross_element, raw, open_element,
      close_element;
  // Full-frame buffers of which CleanUp uses a bounding box's worth.
  cv::Mat labels_buffer, inverse_buffer;
  struct Component {
    int area = 0;
    cv::Rect box;
  };
  std::vector<Component> components;
  std::vector<std::uint8_t> keep;
  std::vector<int> drop;

  void SetPlate(const cv::Mat& plate_bgr) {
    plate.create(plate_bgr.size(), CV_32FC4);
    for (int y = 0; y < plate_bgr.rows; ++y) {
      const std::uint8_t* src = plate_bgr.ptr<std::uint8_t>(y);
      float* dst = plate.ptr<float>(y);
      for (int x = 0; x < plate_bgr.cols; ++x) {
        const float b = src[3 * x], g = src[3 * x + 1], r = src[3 * x + 2];
        dst[4 * x] = b;
        dst[4 * x + 1] = g;
        dst[4 * x + 2] = r;
        dst[4 * x + 3] = 1.f / std::max(b * b + g * g + r * r, 1.f);
      }
    }
    BuildPlanar();
  }

  void RefreshInverseNorms() {
    for (int y = 0; y < plate.rows; ++y) {
      float* p = plate.ptr<float>(y);
      for (int x = 0; x < plate.cols; ++x, p += 4)
        p[3] = 1.f / std::max(p[0] * p[0] + p[1] * p[1] + p[2] * p[2], 1.f);
    }
    BuildPlanar();
  }

  void BuildPlanar() {
    planar.create(4 * plate.rows, plate.cols, CV_32FC1);
    for (int y = 0; y < plate.rows; ++y) {
      const float* p = plate.ptr<float>(y);
      for (int k = 0; k < 4; ++k) {
        float* dst = planar.ptr<float>(4 * y + k);
        for (int x = 0; x < plate.cols; ++x) dst[x] = p[4 * x + k];
      }
    }
  }

  // The mode of frame/plate brightness ratios over a grid of pixels, refined
  // as the mean of the ratios near it.
  double EstimateGain(const cv::Mat& frame_bgr) const {
    if (!options.gain_compensation) return 1.0;
    const int step = options.gain_sample_step;
    std::array<int, kGainBins> histogram{};
    std::vector<float> ratios;
    ratios.reserve(static_cast<std::size_t>(frame_bgr.rows / step + 1) *
                   (frame_bgr.cols / step + 1));
    for (int y = step / 2; y < frame_bgr.rows; y += step) {
      const std::uint8_t* f = frame_bgr.ptr<std::uint8_t>(y);
      const float* p = plate.ptr<float>(y);
      for (int x = step / 2; x < frame_bgr.cols; x += step) {
        const float* e = p + 4 * x;
        if (e[0] + e[1] + e[2] < kGainMinPlateSum) continue;
        const float ratio = (f[3 * x] * e[0] + f[3 * x + 1] * e[1] + f[3 * x + 2] * e[2]) * e[3];
        ratios.push_back(ratio);
        const int bin = static_cast<int>(ratio * (kGainBins / kGainMax));
        if (bin < kGainBins) ++histogram[bin];
      }
    }
    if (ratios.empty()) return 1.0;  // a black plate: nothing to go by
    // Mode of the histogram smoothed over +-2 bins.
    int best = 0, best_count = -1;
    for (int b = 0; b < kGainBins; ++b) {
      int count = 0;
      for (int d = -2; d <= 2; ++d)
        if (b + d >= 0 && b + d < kGainBins) count += histogram[b + d];
      if (count > best_count) best_count = count, best = b;
    }
    const double mode = (best + 0.5) * (kGainMax / kGainBins);
    double sum = 0;
    int n = 0;
    for (float r : ratios)
      if (std::abs(r - mode) <= 0.06 * mode + 0.02) sum += r, ++n;
    return n > 0 ? sum / n : mode;
  }

  // Raw classification into `raw` (0/255); returns the foreground count.
  int ClassifyChromaticity(const cv::Mat& frame_bgr, double gain) {
    raw.create(size, CV_8UC1);
    const float inv_gain = static_cast<float>(1.0 / gain);
    const float lo = static_cast<float>(options.brightness_lower);
    const float hi = static_cast<float>(options.brightness_upper);
    const float a2 =
        static_cast<float>(options.chroma_abs_threshold * options.chroma_abs_threshold);
    const float r2 =
        static_cast<float>(options.chroma_rel_threshold * options.chroma_rel_threshold);
    for (int y = 0; y < size.height; ++y) {
      const std::uint8_t* f = frame_bgr.ptr<std::uint8_t>(y);
      const float* pb = planar.ptr<float>(4 * y);
      const float* pg = planar.ptr<float>(4 * y + 1);
      const float* pr = planar.ptr<float>(4 * y + 2);
      const float* pi = planar.ptr<float>(4 * y + 3);
      std::uint8_t* m = raw.ptr<std::uint8_t>(y);
      int x = 0;
#if CV_SIMD128
      const cv::v_float32x4 v_gain = cv::v_setall_f32(inv_gain), v_lo = cv::v_setall_f32(lo),
                            v_hi = cv::v_setall_f32(hi), v_a2 = cv::v_setall_f32(a2),
                            v_r2 = cv::v_setall_f32(r2), v_two = cv::v_setall_f32(2.f);
      for (; x + 16 <= size.width; x += 16) {
        cv::v_uint8x16 b8, g8, r8;
        cv::v_load_deinterleave(f + 3 * x, b8, g8, r8);
        cv::v_uint16x8 b16[2], g16[2], r16[2];
        cv::v_expand(b8, b16[0], b16[1]);
        cv::v_expand(g8, g16[0], g16[1]);
        cv::v_expand(r8, r16[0], r16[1]);
        cv::v_int32x4 result[4];
        for (int half = 0; half < 2; ++half) {
          cv::v_uint32x4 b32[2], g32[2], r32[2];
          cv::v_expand(b16[half], b32[0], b32[1]);
          cv::v_expand(g16[half], g32[0], g32[1]);
          cv::v_expand(r16[half], r32[0], r32[1]);
          for (int q = 0; q < 2; ++q) {
            const int i = x + 8 * half + 4 * q;
            const cv::v_float32x4 b = cv::v_cvt_f32(cv::v_reinterpret_as_s32(b32[q])) * v_gain;
            const cv::v_float32x4 g = cv::v_cvt_f32(cv::v_reinterpret_as_s32(g32[q])) * v_gain;
            const cv::v_float32x4 r = cv::v_cvt_f32(cv::v_reinterpret_as_s32(r32[q])) * v_gain;
            const cv::v_float32x4 eb = cv::v_load(pb + i), eg = cv::v_load(pg + i),
                                  er = cv::v_load(pr + i), inv_ee = cv::v_load(pi + i);
            const cv::v_float32x4 ie = b * eb + g * eg + r * er;
            const cv::v_float32x4 ii = b * b + g * g + r * r;
            const cv::v_float32x4 ee = eb * eb + eg * eg + er * er;
            const cv::v_float32x4 alpha = ie * inv_ee;
            const cv::v_float32x4 projected2 = ie * alpha;
            const cv::v_float32x4 distortion2 = ii - projected2;
            const cv::v_float32x4 difference2 = ii - v_two * ie + ee;
            const cv::v_float32x4 background =
                (difference2 <= v_a2) | ((alpha >= v_lo) & (alpha <= v_hi) &
                                         (distortion2 <= cv::v_max(v_a2, v_r2 * projected2)));
            result[2 * half + q] = cv::v_reinterpret_as_s32(background);
          }
        }
        // All-ones lanes (background) pack to 0xff; invert for foreground.
        const cv::v_int8x16 packed =
            cv::v_pack(cv::v_pack(result[0], result[1]), cv::v_pack(result[2], result[3]));
        cv::v_store(m + x, ~cv::v_reinterpret_as_u8(packed));
      }
#endif
      for (; x < size.width; ++x) {
        const float b = f[3 * x] * inv_gain, g = f[3 * x + 1] * inv_gain,
                    r = f[3 * x + 2] * inv_gain;
        const float eb = pb[x], eg = pg[x], er = pr[x], inv_ee = pi[x];
        const float ie = b * eb + g * eg + r * er;
        const float ii = b * b + g * g + r * r;
        const float ee = eb * eb + eg * eg + er * er;
        const float alpha = ie * inv_ee;
        const float projected2 = ie * alpha;  // |alpha E|^2
        const float distortion2 = ii - projected2;
        const float difference2 = ii - 2.f * ie + ee;  // |I - E|^2
        const bool background =
            (difference2 <= a2) |
            ((alpha >= lo) & (alpha <= hi) & (distortion2 <= std::max(a2, r2 * projected2)));
        m[x] = static_cast<std::uint8_t>(background ? 0 : 255);
      }
    }
    return cv::countNonZero(raw);
  }

  int ClassifySubtractor(const cv::Mat& frame_bgr, double gain) {
    const cv::Mat* input = &frame_bgr;
    if (std::abs(gain - 1.0) > 1e-3) {
      frame_bgr.convertTo(compensated, -1, 1.0 / gain);
      input = &compensated;
    }
    subtractor->apply(*input, raw, options.subtractor_learning_rate);
    // Shadows (127) are background.
    cv::threshold(raw, raw, 200, 255, cv::THRESH_BINARY);
    return cv::countNonZero(raw);
  }

  void CleanUp(cv::Mat* mask, SilhouetteStats* stats_out) {
    cv::Mat& m = *mask;
    if (options.median_kernel > 1) {
      // The raw mask is binary (0/255), where a k x k median is a majority
      // vote: a box sum and one compare give medianBlur's result exactly
      // (same replicated border), about 3.5x faster at 5 x 5.
      const int k = options.median_kernel;
      cv::boxFilter(raw, vote_sum, CV_16U, cv::Size(k, k), cv::Point(-1, -1), false,
                    cv::BORDER_REPLICATE);
      const int majority = (k * k + 1) / 2;  // of k * k votes (k is odd), 255 each
      cv::compare(vote_sum, majority * 255, raw, cv::CMP_GE);
    }
    if (options.open_kernel > 1)
      cv::morphologyEx(raw, m, cv::MORPH_OPEN, open_element);
    else
      raw.copyTo(m);
    if (options.close_kernel > 1) cv::morphologyEx(m, m, cv::MORPH_CLOSE, close_element);

    const double area = static_cast<double>(size.area());
    // Components: drop the small ones.
    const cv::Rect box = cv::boundingRect(m);
    if (box.area() == 0) return;
    cv::Mat roi = m(box);
    cv::Mat labels = Labels(box.size());
    const int n = cv::connectedComponents(roi, labels, 8, CV_32S);
    const int min_area = static_cast<int>(std::ceil(options.min_component_area_fraction * area));
    if (n == 2) {
      // One component: its area is the box's foreground count.
      if (cv::countNonZero(roi) < min_area) {
        stats_out->components_dropped = 1;
        roi.setTo(0);
        return;
      }
      stats_out->components_kept = 1;
    } else if (n > 2) {
      MeasureComponents(labels, n);
      keep.assign(n, 0);
      for (int label = 1; label < n; ++label) {
        if (components[label].area >= min_area) {
          keep[label] = 1;
          ++stats_out->components_kept;
        } else {
          ++stats_out->components_dropped;
        }
      }
    }
    if (stats_out->components_dropped > 0) {
      for (int label = 1; label < n; ++label) {
        if (keep[label]) continue;
        // Small components: clear them inside their own boxes.
        const cv::Rect& b = components[label].box;
        for (int y = b.y; y < b.y + b.height; ++y) {
          const int* l = labels.ptr<int>(y);
          std::uint8_t* p = roi.ptr<std::uint8_t>(y);
          for (int x = b.x; x < b.x + b.width; ++x)
            if (l[x] == label) p[x] = 0;
        }
      }
    }
    // Holes: background components of the foreground's bounding box that
    // don't touch its border (outside the box is all background, so a
    // component touching the border reaches the image's border).
    if (options.max_hole_area_fraction <= 0 || stats_out->components_kept == 0) return;
    const cv::Rect kept_box = cv::boundingRect(m);
    cv::Mat kept = m(kept_box);
    cv::Mat inverse(kept_box.size(), CV_8UC1, inverse_buffer.data);
    cv::bitwise_not(kept, inverse);
    labels = Labels(kept_box.size());
    const int holes = cv::connectedComponents(inverse, labels, 4, CV_32S);
    if (holes < 2) return;  // no background in the box at all
    // One background component that reaches the box's border is the
    // outside: no hole, and no need to measure.
    if (holes == 2 && TouchesBorder(inverse)) return;
    MeasureComponents(labels, holes);
    const int max_hole = static_cast<int>(options.max_hole_area_fraction * area);
    for (int label = 1; label < holes; ++label) {
      const cv::Rect& b = components[label].box;
      const bool touches =
          b.x == 0 || b.y == 0 || b.x + b.width == kept.cols || b.y + b.height == kept.rows;
      if (touches || components[label].area > max_hole) continue;
      ++stats_out->holes_filled;
      for (int y = b.y; y < b.y + b.height; ++y) {
        const int* l = labels.ptr<int>(y);
        std::uint8_t* p = kept.ptr<std::uint8_t>(y);
        for (int x = b.x; x < b.x + b.width; ++x)
          if (l[x] == label) p[x] = 255;
      }
    }
  }

  // Whether `image` has a non-zero pixel on its border.
  static bool TouchesBorder(const cv::Mat& image) {
    const int last_row = image.rows - 1, last_col = image.cols - 1;
    if (cv::countNonZero(image.row(0)) > 0 || cv::countNonZero(image.row(last_row)) > 0)
      return true;
    for (int y = 1; y < last_row; ++y) {
      const std::uint8_t* p = image.ptr<std::uint8_t>(y);
      if (p[0] || p[last_col]) return true;
    }
    return false;
  }

  // A continuous view of the full-frame label buffer, so that labelling
  // writes in place instead of allocating (and faulting in) a buffer of each
  // frame's bounding-box size.
  cv::Mat Labels(cv::Size roi) { return cv::Mat(roi, CV_32S, labels_buffer.data); }

  // Area and bounding box of each label 0..n-1 of `labels` into
  // `components`, in one pass (connectedComponentsWithStats takes about ten
  // times as long as the labelling itself).
  void MeasureComponents(const cv::Mat& labels, int n) {
    components.assign(n, Component{});
    std::vector<int> x0(n, labels.cols), y0(n, labels.rows), x1(n, -1), y1(n, -1);
    for (int y = 0; y < labels.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      for (int x = 0; x < labels.cols; ++x) {
        const int label = l[x];
        ++components[label].area;
        x0[label] = std::min(x0[label], x);
        x1[label] = std::max(x1[label], x);
        y0[label] = std::min(y0[label], y);
        y1[label] = y;
      }
    }
    for (int label = 0; label < n; ++label)
      if (components[label].area > 0)
        components[label].box =
            cv::Rect(x0[label], y0[label], x1[label] - x0[label] + 1, y1[label] - y0[label] + 1);
  }

  // The image box-filtered into `filtered` (or itself without prefilter).
  const cv::Mat& Prefilter(const cv::Mat& image) {
    if (options.prefilter_kernel <= 1) return image;
    const int k = options.prefilter_kernel;
    cv::blur(image, filtered, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    return filtered;
  }

  // Drops outline pixels of `m` whose colour (in `frame_bgr`, gain-
  // compensated) covers less than half the way from the plate's colour to
  // the mean of their interior 8-neighbours'.
  int RefineEdges(const cv::Mat& frame_bgr, double gain, cv::Mat* mask) {
    cv::Mat& m = *mask;
    const cv::Rect box = cv::boundingRect(m);
    if (box.area() == 0) return 0;
    // One pixel of margin so that neighbours can be read without checks.
    const cv::Rect padded =
        (box + cv::Size(2, 2) - cv::Point(1, 1)) & cv::Rect(0, 0, m.cols, m.rows);
    cv::erode(m(padded), interior, cross_element, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
              cv::Scalar(0));
    const float inv_gain = static_cast<float>(1.0 / gain);
    int dropped = 0;
    drop.clear();
    for (int y = 1; y + 1 < padded.height; ++y) {
      const int gy = padded.y + y;
      const std::uint8_t* row = m.ptr<std::uint8_t>(gy);
      const std::uint8_t* in_rows[3] = {interior.ptr<std::uint8_t>(y - 1),
                                        interior.ptr<std::uint8_t>(y),
                                        interior.ptr<std::uint8_t>(y + 1)};
      const std::uint8_t* f_rows[3] = {frame_bgr.ptr<std::uint8_t>(gy - 1),
                                       frame_bgr.ptr<std::uint8_t>(gy),
                                       frame_bgr.ptr<std::uint8_t>(gy + 1)};
      const float* e = plate.ptr<float>(gy);
      for (int x = 1; x + 1 < padded.width; ++x) {
        const int gx = padded.x + x;
        if (!row[gx] || in_rows[1][x]) continue;  // background or interior
        float fb = 0, fg = 0, fr = 0;
        int n = 0;
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (in_rows[dy][x + dx]) {
              const std::uint8_t* q = f_rows[dy] + 3 * (gx + dx);
              fb += q[0], fg += q[1], fr += q[2], ++n;
            }
        if (n == 0) continue;  // a thin part: nothing to compare with
        const float s = inv_gain / static_cast<float>(n);
        const float* pe = e + 4 * gx;
        const float db = fb * s - pe[0], dg = fg * s - pe[1], dr = fr * s - pe[2];
        const std::uint8_t* p = f_rows[1] + 3 * gx;
        const float pb = p[0] * inv_gain - pe[0], pg = p[1] * inv_gain - pe[1],
                    pr = p[2] * inv_gain - pe[2];
        const float contrast2 = db * db + dg * dg + dr * dr;
        const float along = pb * db + pg * dg + pr * dr;
        if (along < 0.5f * contrast2) drop.push_back(gy * m.cols + gx);
      }
    }
    std::uint8_t* data = m.data;
    for (int index : drop) {
      data[(index / m.cols) * m.step + index % m.cols] = 0;
      ++dropped;
    }
    return dropped;
  }

  void CheckImage(const cv::Mat& image, const char* what) const {
    if (image.empty()) throw InputError(std::string("silhouette: the ") + what + " is empty");
    if (image.type() != ExpectedType(options.pixel_format))
      throw InputError(std::string("silhouette: the ") + what + " is not " +
                       std::string(PixelFormatName(options.pixel_format)) + " (OpenCV type " +
                       std::to_string(image.type()) + ")");
    if (!size.empty() && image.size() != size)
      throw InputError(std::string("silhouette: the ") + what + " is " +
                       std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                       ", the plate " + std::to_string(size.width) + "x" +
                       std::to_string(size.height));
  }
};

SilhouetteExtractor::SilhouetteExtractor(const cv::Mat& background_plate,
                                         const SilhouetteOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SilhouetteOptions: " + why);
  Impl& impl = *impl_;
  impl.options = options;
  impl.CheckImage(background_plate, "background plate");
  impl.size = background_plate.size();
  cv::Mat scratch;
  const cv::Mat& plate_bgr =
      impl.Prefilter(AsBgr(background_plate, options.pixel_format, &scratch));
  impl.SetPlate(plate_bgr);
  if (options.open_kernel > 1)
    impl.open_element = cv::getStructuringElement(
        cv::MORPH_RECT, cv::Size(options.open_kernel, options.open_kernel));
  if (options.close_kernel > 1)
    impl.close_element = cv::getStructuringElement(
        cv::MORPH_RECT, cv::Size(options.close_kernel, options.close_kernel));
  impl.labels_buffer.create(impl.size, CV_32S);
  impl.inverse_buffer.create(impl.size, CV_8UC1);
  impl.cross_element = cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3));
  cv::Mat ignored;
  if (options.method == SilhouetteMethod::kMog2) {
    auto mog2 = cv::createBackgroundSubtractorMOG2(500, 16, true);
    if (options.subtractor_threshold > 0) mog2->setVarThreshold(options.subtractor_threshold);
    mog2->setShadowThreshold(options.subtractor_shadow_tau);
    mog2->setShadowValue(127);
    mog2->apply(plate_bgr, ignored, 1.0);  // the plate alone initialises the model
    impl.subtractor = mog2;
  } else if (options.method == SilhouetteMethod::kKnn) {
    auto knn = cv::createBackgroundSubtractorKNN(kKnnHistory, 400, true);
    if (options.subtractor_threshold > 0) knn->setDist2Threshold(options.subtractor_threshold);
    knn->setShadowThreshold(options.subtractor_shadow_tau);
    knn->setShadowValue(127);
    // KNN keeps short-, mid- and long-term samples per pixel, refreshed on
    // its own schedule: fill them all by learning the plate over a short
    // history at the automatic rate.
    for (int k = 0; k < 3 * kKnnHistory; ++k) knn->apply(plate_bgr, ignored, -1);
    impl.subtractor = knn;
  }
}

SilhouetteExtractor::~SilhouetteExtractor() = default;
SilhouetteExtractor::SilhouetteExtractor(SilhouetteExtractor&&) noexcept = default;
SilhouetteExtractor& SilhouetteExtractor::operator=(SilhouetteExtractor&&) noexcept = default;

const SilhouetteOptions& SilhouetteExtractor::options() const { return impl_->options; }
cv::Size SilhouetteExtractor::size() const { return impl_->size; }

bool SilhouetteExtractor::Extract(const cv::Mat& frame, cv::Mat* mask, SilhouetteStats* stats) {
  if (mask == nullptr) throw std::invalid_argument("SilhouetteExtractor::Extract: null mask");
  Impl& impl = *impl_;
  impl.CheckImage(frame, "frame");
  SilhouetteStats local;
  SilhouetteStats& s = stats ? *stats : local;
  s = SilhouetteStats{};
  const cv::Mat& bgr = impl.Prefilter(AsBgr(frame, impl.options.pixel_format, &impl.bgr));
  s.gain = impl.EstimateGain(bgr);
  mask->create(impl.size, CV_8UC1);
  if (s.gain < impl.options.min_gain) {
    mask->setTo(0);
    return false;
  }
  s.raw_foreground = impl.options.method == SilhouetteMethod::kChromaticity
                         ? impl.ClassifyChromaticity(bgr, s.gain)
                         : impl.ClassifySubtractor(bgr, s.gain);
  impl.CleanUp(mask, &s);
  if (impl.options.refine_edges) s.edge_pixels_dropped = impl.RefineEdges(bgr, s.gain, mask);
  s.foreground = cv::countNonZero(*mask);
  return true;
}

void SilhouetteExtractor::UpdateBackground(const cv::Mat& frame, const cv::Mat& mask, double rate) {
  Impl& impl = *impl_;
  if (!(rate > 0 && rate <= 1))
    throw std::invalid_argument("SilhouetteExtractor::UpdateBackground: rate must be in (0, 1]");
  impl.CheckImage(frame, "frame");
  if (mask.type() != CV_8UC1 || mask.size() != impl.size)
    throw InputError("silhouette: the mask is not CV_8UC1 of the plate's size");
  const cv::Mat& bgr = impl.Prefilter(AsBgr(frame, impl.options.pixel_format, &impl.bgr));
  const double gain = impl.EstimateGain(bgr);
  if (gain < impl.options.min_gain) return;  // a black frame teaches nothing
  if (impl.subtractor) {
    const cv::Mat* input = &bgr;
    if (std::abs(gain - 1.0) > 1e-3) {
      bgr.convertTo(impl.compensated, -1, 1.0 / gain);
      input = &impl.compensated;
    }
    cv::Mat ignored;
    impl.subtractor->apply(*input, ignored, rate);
    return;
  }
  const float w = static_cast<float>(rate), inv_gain = static_cast<float>(1.0 / gain);
  for (int y = 0; y < impl.size.height; ++y) {
    const std::uint8_t* f = bgr.ptr<std::uint8_t>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    float* p = impl.plate.ptr<float>(y);
    for (int x = 0; x < impl.size.width; ++x) {
      if (m[x]) continue;
      for (int c = 0; c < 3; ++c) p[4 * x + c] += w * (f[3 * x + c] * inv_gain - p[4 * x + c]);
    }
  }
  impl.RefreshInverseNorms();
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != CV_8UC1 || b.type() != CV_8UC1 || a.size() != b.size())
    throw std::invalid_argument("MaskIoU: masks must be CV_8UC1 of one size");
  long long intersection = 0, uni = 0;
  for (int y = 0; y < a.rows; ++y) {
    const std::uint8_t* pa = a.ptr<std::uint8_t>(y);
    const std::uint8_t* pb = b.ptr<std::uint8_t>(y);
    for (int x = 0; x < a.cols; ++x) {
      const bool ia = pa[x] != 0, ib = pb[x] != 0;
      intersection += ia && ib;
      uni += ia || ib;
    }
  }
  return uni == 0 ? 1.0 : static_cast<double>(intersection) / static_cast<double>(uni);
}

}  // namespace scanimate::acquisition
