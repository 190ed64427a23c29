#pragma once
// Silhouette extraction: one camera's frames against its background plate
// (the empty studio) give a binary mask of the performer.
//
// The default method (kChromaticity) compares every pixel with the plate in a
// shadow-robust colour space (Horprasert et al.'s brightness and chromaticity
// distortion): with I the frame's colour and E the plate's, both BGR vectors,
//   brightness ratio  alpha = (I . E) / (E . E) / gain
//   colour distance   d     = |I / gain - alpha E|   (8-bit levels)
// where gain is the frame's global exposure gain, estimated from the frame
// itself (flicker and lighting changes scale the whole image). A pixel is
// background when alpha lies within [brightness_lower, brightness_upper]
// and d is within the chromaticity threshold: a cast shadow darkens the floor
// (alpha < 1) without changing its colour. The raw mask is then cleaned:
// opened (speckle), closed (gaps), components smaller than
// min_component_area_fraction of the image dropped, small holes filled.
//
// kMog2 / kKnn run OpenCV's background subtractors (trained on the plate,
// shadow detection on, shadows counted as background) on the gain-
// compensated frame, followed by the same clean-up.
//
// docs/silhouettes.md has the measured quality and speed.
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "scanimate/core/session.h"

namespace scanimate::acquisition {

enum class SilhouetteMethod {
  kChromaticity,  // plate model, brightness ratio + colour distance (default)
  kMog2,          // cv::BackgroundSubtractorMOG2
  kKnn,           // cv::BackgroundSubtractorKNN
};

struct SilhouetteOptions {
  SilhouetteMethod method = SilhouetteMethod::kChromaticity;
  // Pixel format of the plate and the frames: kBgr8 (CV_8UC3), kBayerBggr8
  // (CV_8UC1 BGGR mosaic, debayered here with cv::COLOR_BayerRG2BGR) or
  // kMono8 (CV_8UC1 grey: brightness only, no colour cue).
  PixelFormat pixel_format = PixelFormat::kBgr8;

  // kChromaticity: a pixel is background when its brightness ratio to the
  // plate lies within [brightness_lower, brightness_upper] (below 1: shadow)
  // and its colour distance d is at most
  // max(chroma_abs_threshold, chroma_rel_threshold * |alpha E|).
  double brightness_lower = 0.3;       // darkest shadow still background (0, 1]
  double brightness_upper = 1.25;      // brightest background [1, inf)
  double chroma_abs_threshold = 5;     // 8-bit levels: the noise floor (> 0)
  double chroma_rel_threshold = 0.03;  // fraction of the pixel's brightness (>= 0)

  // Box filter applied to plate and frames before classification (odd, 0..7;
  // 0 or 1: none): averages sensor noise down so that the thresholds can be
  // tight, at the cost of about (k - 1) / 2 pixels of blurred outline.
  int prefilter_kernel = 0;
  // Median filter of the raw mask (odd, 0..7; 0 or 1: none): a majority vote
  // that removes noise speckle and fills pinholes without moving straight
  // outlines.
  int median_kernel = 5;

  // kMog2 / kKnn: the subtractor's own threshold (MOG2 varThreshold,
  // squared Mahalanobis distance; KNN dist2Threshold, squared distance in
  // levels) and its shadow ratio bound (tau); 0 keeps OpenCV's default.
  double subtractor_threshold = 0;
  double subtractor_shadow_tau = 0.3;
  // Learning rate of the subtractor per frame (0: the plate model stays
  // frozen, so a performer standing still never fades into the background).
  double subtractor_learning_rate = 0;

  // Global exposure gain per frame, estimated from a grid of pixels as the
  // robust mode of frame/plate brightness ratios (flicker and lighting
  // changes then don't flood the mask). false: gain 1.
  bool gain_compensation = true;
  int gain_sample_step = 4;  // grid spacing of the pixels sampled (>= 1)
  // Frames whose estimated gain is below this (a black frame: lens cap, dead
  // sensor) give an empty mask and report it (Extract returns false).
  double min_gain = 0.15;

  // Morphology, square kernels (0 or 1: skip the step).
  int open_kernel = 3;   // removes speckle (odd, 0..15)
  int close_kernel = 3;  // closes cracks (odd, 0..31)
  // Connected components smaller than this fraction of the image are
  // dropped; holes (background enclosed by foreground) smaller than
  // max_hole_area_fraction of the image are filled.
  double min_component_area_fraction = 0.0003;  // [0, 1)
  double max_hole_area_fraction = 0.0005;       // [0, 1); 0: no hole filling
  // Outline pixels are often mixed (part performer, part studio): keep one
  // only when its colour is at least half way from the plate's towards its
  // inner neighbours' (coverage >= 0.5), as the pixel-centre ground truth.
  bool refine_edges = true;

  bool IsValid(std::string* why) const;
};

// What one Extract call found (for health reports and tests).
struct SilhouetteStats {
  double gain = 1;          // estimated exposure gain of the frame
  int raw_foreground = 0;   // pixels classified foreground before clean-up
  int foreground = 0;       // pixels of the final mask
  int components_kept = 0;  // connected components in the final mask
  int components_dropped = 0;
  int holes_filled = 0;
  int edge_pixels_dropped = 0;  // by refine_edges
};

// One camera's extractor. Movable, not copyable; not thread-safe (use one per
// camera and thread).
class SilhouetteExtractor {
 public:
  // `background_plate` is the empty studio seen by this camera in
  // options.pixel_format. Throws std::invalid_argument when the options are
  // not valid, InputError when the plate is empty or not of that format.
  SilhouetteExtractor(const cv::Mat& background_plate, const SilhouetteOptions& options);
  ~SilhouetteExtractor();
  SilhouetteExtractor(SilhouetteExtractor&&) noexcept;
  SilhouetteExtractor& operator=(SilhouetteExtractor&&) noexcept;

  // Writes the silhouette of `frame` (the plate's size and format) into
  // `mask` (CV_8UC1, 255 performer, 0 background; reallocated as needed).
  // Returns false (and an all-zero mask) when the frame is too dark to judge
  // (estimated gain below options.min_gain). Throws InputError when the frame
  // does not match the plate's size or format. `stats` may be null.
  bool Extract(const cv::Mat& frame, cv::Mat* mask, SilhouetteStats* stats = nullptr);

  // Blends `frame` into the plate where `mask` is 0 (background), divided by
  // the frame's gain: plate += rate * (frame / gain - plate), rate in (0, 1].
  // For slow changes of the empty studio; with kMog2 / kKnn it feeds the
  // subtractor at that learning rate instead. Throws InputError on a size or
  // format mismatch, std::invalid_argument on a bad rate.
  void UpdateBackground(const cv::Mat& frame, const cv::Mat& mask, double rate);

  const SilhouetteOptions& options() const;
  cv::Size size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Intersection over union of two CV_8UC1 masks (non-zero = inside) of one
// size; 1 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace scanimate::acquisition
