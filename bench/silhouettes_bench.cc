// Silhouette-extraction benchmark: frame sets of the default 8-camera rig
// rendered by the simulated studio (sensor noise, soft shadows, exposure
// flicker of +-15 % and a lighting change half way), each view's silhouette
// extracted against its background plate on one thread (cv::setNumThreads(1);
// rendering is not timed) and compared with the ground truth. Then the same at
// 1280x1024 on a few frame sets. Prints figures and, as the last line, one
// JSON object. Never fails on time.
//
//   bench_silhouettes [--quick] [--frames N] [--large-frames N] [--width W --height H]
//                     [--method chromaticity|mog2|knn] [--bayer] [--triangles N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_cli.h"
#include "scanimate/acquisition/silhouette.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/output_location.h"
#include "scanimate/sim/studio.h"

namespace scanimate::acquisition {
namespace {

using Clock = std::chrono::steady_clock;

struct CaseResult {
  int views = 0, width = 0, height = 0, frames = 0;
  double mpix_per_s = 0;
  double ms_per_view = 0;
  double iou_mean = 0;       // over all views and frames
  double iou_min_view = 1;   // the worst view's mean
  double iou_min_frame = 1;  // the worst single view frame
  int worst_view = 0;
};

CaseResult RunCase(const sim::Person& performer, const tracking::MotionClip& motion, int width,
                   int height, int frames, bool bayer, const SilhouetteOptions& base,
                   const std::string& dump) {
  sim::SimulationOptions options;
  options.rig.width = width;
  options.rig.height = height;
  options.studio.bayer = bayer;
  options.faults.flicker_amplitude = 0.15;
  const int stride = 7;  // rig frames between the frame sets measured: varied poses
  options.faults.lighting_change_frame = stride * (frames / 2);
  sim::StudioSimulation simulation(performer, motion, options);
  const std::vector<cv::Mat> plates = simulation.RenderBackgrounds();
  SilhouetteOptions extractor_options = base;
  extractor_options.pixel_format = bayer ? PixelFormat::kBayerBggr8 : PixelFormat::kBgr8;
  std::vector<SilhouetteExtractor> extractors;
  for (const cv::Mat& plate : plates) extractors.emplace_back(plate, extractor_options);
  const int views = static_cast<int>(plates.size());

  std::vector<double> view_iou(views, 0.0);
  std::vector<int> view_frames(views, 0);
  CaseResult result;
  result.views = views;
  result.width = width;
  result.height = height;
  double seconds = 0, pixels = 0, iou_sum = 0, false_pos = 0, false_neg = 0, truth = 0;
  int iou_count = 0;
  sim::SimulatedFrameSet set;
  cv::Mat mask;
  for (int k = 0; k < frames; ++k) {
    const std::int64_t frame = std::min<std::int64_t>(k * stride, simulation.num_frames() - 1);
    simulation.RenderFrameSet(frame, &set);
    for (int c = 0; c < views; ++c) {
      const sim::SimulatedCameraFrame& camera = set.cameras[c];
      if (!camera.fate.delivered || camera.fate.dark) continue;
      // Steady state, as a daemon runs: the first call of each extractor
      // (buffer allocation, first touch of its pages) is not timed.
      if (k == 0) extractors[c].Extract(camera.image, &mask);
      const auto start = Clock::now();
      extractors[c].Extract(camera.image, &mask);
      seconds += std::chrono::duration<double>(Clock::now() - start).count();
      pixels += static_cast<double>(width) * height;
      const double iou = MaskIoU(mask, camera.silhouette);
      {
        cv::Mat fp, fn;
        cv::compare(mask, camera.silhouette, fp, cv::CMP_GT);
        cv::compare(mask, camera.silhouette, fn, cv::CMP_LT);
        false_pos += cv::countNonZero(fp);
        false_neg += cv::countNonZero(fn);
        truth += cv::countNonZero(camera.silhouette);
      }
      if (!dump.empty() && k == 0) {
        WriteImageFile(dump + "/frame" + std::to_string(c) + ".png", camera.image);
        WriteImageFile(dump + "/plate" + std::to_string(c) + ".png", plates[c]);
        WriteImageFile(dump + "/mask" + std::to_string(c) + ".png", mask);
        WriteImageFile(dump + "/truth" + std::to_string(c) + ".png", camera.silhouette);
        cv::Mat vis = camera.image.clone();
        vis.setTo(cv::Scalar(0, 0, 255), mask > camera.silhouette);
        vis.setTo(cv::Scalar(255, 0, 0), mask < camera.silhouette);
        const cv::Rect box = cv::boundingRect(camera.silhouette | mask);
        cv::Mat side;
        cv::hconcat(camera.image(box), vis(box), side);
        cv::hconcat(side, plates[c](box), side);
        cv::resize(side, side, cv::Size(), 2, 2, cv::INTER_NEAREST);
        WriteImageFile(dump + "/vis" + std::to_string(c) + ".png", side);
      }
      view_iou[c] += iou;
      ++view_frames[c];
      iou_sum += iou;
      ++iou_count;
      result.iou_min_frame = std::min(result.iou_min_frame, iou);
    }
    ++result.frames;
  }
  result.mpix_per_s = pixels / 1e6 / seconds;
  result.ms_per_view = 1e3 * seconds / std::max(iou_count, 1);
  result.iou_mean = iou_sum / std::max(iou_count, 1);
  for (int c = 0; c < views; ++c) {
    const double mean = view_iou[c] / std::max(view_frames[c], 1);
    if (mean < result.iou_min_view) result.iou_min_view = mean, result.worst_view = c;
  }
  std::printf("%d views of %dx%d, %d frame sets (flicker +-15 %%, lighting change at frame %lld)\n",
              views, width, height, result.frames,
              static_cast<long long>(options.faults.lighting_change_frame));
  for (int c = 0; c < views; ++c)
    std::printf("  cam%d  mean IoU %.4f\n", c, view_iou[c] / std::max(view_frames[c], 1));
  std::printf("  false positives %.2f %%, false negatives %.2f %% of the true silhouettes' area\n",
              100 * false_pos / truth, 100 * false_neg / truth);
  std::printf("  extraction %.2f ms per view on one thread -> %.1f Mpixel/s\n", result.ms_per_view,
              result.mpix_per_s);
  std::printf("  IoU mean %.4f, worst view (cam%d) %.4f, worst single frame %.4f\n",
              result.iou_mean, result.worst_view, result.iou_min_view, result.iou_min_frame);
  return result;
}

struct BenchOptions {
  int frames = 20;
  int large_frames = 4;  // at 1280x1024; 0: none
  int width = 640;
  int height = 480;
  bool bayer = false;
  std::string dump;  // folder for the masks; empty: none
  SilhouetteOptions silhouettes;
  sim::PersonOptions person;
};

int Run(const BenchOptions& o) {
  const int frames = o.frames, large_frames = o.large_frames, width = o.width, height = o.height;
  const bool bayer = o.bayer;
  const std::string& dump = o.dump;
  const SilhouetteOptions& options = o.silhouettes;
  const sim::PersonOptions& person_options = o.person;
  if (!dump.empty()) CheckOutputLocation(dump, "--dump");
  std::string why;
  if (!options.IsValid(&why) || !person_options.IsValid(&why)) throw InputError(why);
  cv::setNumThreads(1);

  const sim::Person performer = sim::GeneratePerson(person_options);
  sim::WalkOptions walk;
  walk.shape = performer.shape;
  const tracking::MotionClip motion = sim::GenerateWalk(walk);
  std::printf("performer: %lld triangles; method %s; %s input\n",
              static_cast<long long>(performer.rest_mesh.F.rows()),
              options.method == SilhouetteMethod::kChromaticity ? "chromaticity"
              : options.method == SilhouetteMethod::kMog2       ? "mog2"
                                                                : "knn",
              bayer ? "Bayer BGGR" : "BGR");

  const CaseResult main = RunCase(performer, motion, width, height, frames, bayer, options, dump);
  const double vga_mpix = 8.0 * 640 * 480 * 25 / 1e6;
  const double cores_vga = vga_mpix / main.mpix_per_s;
  std::printf("  8 x 640x480 at 25 fps (%.1f Mpixel/s): %.2f cores\n", vga_mpix, cores_vga);
  std::string large_json;
  if (large_frames > 0) {
    const CaseResult large =
        RunCase(performer, motion, 1280, 1024, large_frames, bayer, options, dump);
    const double sxga_mpix = 8.0 * 1280 * 1024 * 30 / 1e6;
    const double cores_sxga = sxga_mpix / large.mpix_per_s;
    std::printf("  8 x 1280x1024 at 30 fps (%.1f Mpixel/s): %.2f cores\n", sxga_mpix, cores_sxga);
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, ", \"cores_at_30fps_1280x1024\": %.3f", cores_sxga);
    large_json = buffer;
  }
  std::printf(
      "{\"views\": %d, \"width\": %d, \"height\": %d, \"mpix_per_s\": %.1f, "
      "\"cores_at_25fps_vga\": %.3f, \"iou_mean\": %.4f, \"iou_min\": %.4f%s}\n",
      main.views, main.width, main.height, main.mpix_per_s, cores_vga, main.iou_mean,
      main.iou_min_view, large_json.c_str());
  return 0;
}

}  // namespace
}  // namespace scanimate::acquisition

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  using scanimate::acquisition::SilhouetteMethod;
  scanimate::acquisition::BenchOptions o;
  o.person.target_triangles = 50000;
  scanimate::acquisition::SilhouetteOptions& s = o.silhouettes;
  bool quick = false;
  CLI::App cli("Silhouette extraction on one core against the simulated studio's ground truth",
               "bench_silhouettes");
  cli.add_flag("--quick", quick, "3 frame sets, 1 large, a 20 K-triangle performer (smoke test)");
  cli.add_option("--frames", o.frames, "Frame sets at --width x --height")
      ->check(BoundedCount(1, 100000));
  cli.add_option("--large-frames", o.large_frames, "Frame sets at 1280x1024 (0: none)")
      ->check(BoundedCount(0, 100000));
  cli.add_option("--width", o.width, "Image width")->check(BoundedCount(16, 1920));
  cli.add_option("--height", o.height, "Image height")->check(BoundedCount(16, 1200));
  cli.add_option("--triangles", o.person.target_triangles, "Performer triangles")
      ->check(BoundedCount(20000, 500000));
  cli.add_option("--dump", o.dump, "Write the masks into this folder");
  cli.add_option("--lower", s.brightness_lower, "Brightness lower bound")->check(FiniteNumber());
  cli.add_option("--upper", s.brightness_upper, "Brightness upper bound")->check(FiniteNumber());
  cli.add_option("--abs", s.chroma_abs_threshold, "Chroma absolute threshold")
      ->check(FiniteNumber());
  cli.add_option("--rel", s.chroma_rel_threshold, "Chroma relative threshold")
      ->check(FiniteNumber());
  cli.add_option("--prefilter", s.prefilter_kernel, "Prefilter kernel")->check(BoundedCount(0, 99));
  cli.add_option("--median", s.median_kernel, "Median kernel")->check(BoundedCount(0, 99));
  bool no_refine = false;
  cli.add_flag("--no-refine", no_refine, "No edge refinement");
  cli.add_option("--open", s.open_kernel, "Opening kernel")->check(BoundedCount(0, 99));
  cli.add_option("--close", s.close_kernel, "Closing kernel")->check(BoundedCount(0, 99));
  cli.add_flag("--bayer", o.bayer, "Raw BGGR Bayer input");
  AddChoice(&cli, "--method", s.method,
            {{"chromaticity", SilhouetteMethod::kChromaticity},
             {"mog2", SilhouetteMethod::kMog2},
             {"knn", SilhouetteMethod::kKnn}},
            "Extraction method");
  return ParseAndRun(cli, argc, argv, [&] {
    if (no_refine) s.refine_edges = false;
    if (quick) {
      o.frames = 3;
      o.large_frames = 1;
      o.person.target_triangles = 20000;
    }
    return scanimate::acquisition::Run(o);
  });
}
