// Tracker benchmark (issue 11 "Accuracy and speed"): simulated sessions of
// the default 8-camera rig (640x480, the simulator's default noise) of
// performers whose body is not the template, each moving through a clip,
// are rendered once into a cache folder (reused on later runs), then tracked
// by the offline tracker (`scanimate track`'s library, track_session.h) and
// scored against their ground truth:
//   mpjpe_mm               mean per-joint position error (the 16 joints)
//   max_mm                 the worst frame's mean joint error
//   iou_min                the fitted template, rasterised into every view,
//                          against the true silhouette: the worst view's mean
//   fps                    frames per second inside the tracker (wall time)
//   cores_at_25fps         the tracker's CPU time per frame x 25
//   one_view_off_mpjpe_mm  mean error with cam0 left out for the whole clip
//   lost                   frames the tracker marked lost (the fault case:
//                          --drop-rate 0.01 --jitter-ms 3, none allowed)
// Clip i goes with performer i (modulo the list). Prints figures and, as the
// last line, one JSON object of arrays, one entry per case. Never fails on
// time.
//
//   bench_track [--quick] [--clips LIST] [--performers LIST] [--seconds S]
//               [--cache DIR] [--width W --height H] [--cameras N] [--no-one-view-off]
//               [--drop-rate P --jitter-ms MS] [--overlays DIR]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "bench_cli.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/progress.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/performer_spec.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/template_body.h"
#include "scanimate/tracking/track_session.h"

namespace scanimate::tracking {
namespace {

namespace fs = std::filesystem;
using ::scanimate::bench::JsonArray;
using ::scanimate::bench::JsonNumber;

// The CMU clips of ../shared/data/mocap, and the generated walk.
const std::vector<std::string> kDefaultClips = {"walk", "12_03_walk", "131_01_start_walk_stop",
                                                "60_10_salsa"};
const std::vector<std::string> kDefaultPerformers = {"tall_slim", "short_heavy", "child",
                                                     "makehuman:heavy_male"};

struct BenchOptions {
  std::vector<std::string> clips = kDefaultClips;
  std::vector<std::string> performers = kDefaultPerformers;
  double seconds = 10;
  int width = 640;
  int height = 480;
  int cameras = 8;
  int triangles = 50000;
  bool one_view_off = true;
  fs::path cache;
  fs::path overlays;       // empty: none written
  double drop_rate = 0.0;  // the sessions' faults (issue 11: 0.01 and 3 ms)
  double jitter_ms = 0.0;
  int threads = 1;                                       // the tracker's (TrackerOptions::threads)
  int max_iterations = TrackerOptions{}.max_iterations;  // the tracker's
};

struct CaseResult {
  std::string clip, performer;
  double mpjpe_mm = NAN, max_mm = NAN, iou_min = NAN, fps = NAN, cores = NAN;
  double one_view_off_mm = NAN;
  std::int64_t frames = 0, lost = 0;
};

fs::path MocapFile(const std::string& clip) {
  return fs::path(SCANIMATE_SHARED_DATA) / "mocap" / (clip + ".bvh");
}

MotionClip MakeMotion(const std::string& clip, const BodyShape& shape, double seconds) {
  if (clip == "walk") {
    sim::WalkOptions walk;
    walk.duration_s = seconds;
    walk.shape = shape;
    return sim::GenerateWalk(walk);
  }
  const fs::path file = MocapFile(clip);
  if (!fs::exists(file))
    throw InputError("--clips: '" + clip + "': no " + file.string() + " (or 'walk')");
  const BvhMotion bvh = ReadBvh(file);
  sim::BvhImportOptions import;
  import.shape = shape;
  import.performer_height_m = shape.Height();
  return sim::ImportBvh(bvh, sim::DetectBvhMapping(bvh), import);
}

std::string CaseName(const BenchOptions& o, const std::string& clip, const std::string& performer) {
  std::string name =
      clip + "_" + performer + "_" + std::to_string(static_cast<int>(o.seconds * 1000)) + "ms_" +
      std::to_string(o.cameras) + "x" + std::to_string(o.width) + "x" + std::to_string(o.height);
  if (o.drop_rate > 0.0 || o.jitter_ms > 0.0) {
    char faults[64];
    std::snprintf(faults, sizeof faults, "_drop%g_jitter%gms", o.drop_rate, o.jitter_ms);
    name += faults;
  }
  std::replace(name.begin(), name.end(), ':', '-');
  return name;
}

// The session of a case: reused from the cache when a finished one is there.
fs::path EnsureSession(const BenchOptions& o, const std::string& clip,
                       const std::string& performer) {
  const fs::path folder = o.cache / CaseName(o, clip, performer) / "session";
  if (fs::exists(folder / "session.yaml")) {
    const SessionReader reader(folder);
    if (reader.warnings().empty()) {
      std::printf("  session reused: %s\n", folder.string().c_str());
      return folder;
    }
  }
  sim::PerformerSpec spec;
  spec.performer = performer;
  spec.triangles = o.triangles;
  spec.makehuman_dir = fs::path(SCANIMATE_SHARED_DATA) / "makehuman";
  const sim::Person person = sim::MakePerformer(spec);
  const MotionClip motion = MakeMotion(clip, person.shape, o.seconds);
  sim::SimulationOptions options;
  options.rig.num_cameras = o.cameras;
  options.rig.width = o.width;
  options.rig.height = o.height;
  sim::FaultSpec faults;
  faults.drop_rate = o.drop_rate;
  faults.jitter_ms = o.jitter_ms;
  options.faults = sim::MakeFaultOptions(faults, o.cameras, 1);
  options.num_frames = std::min<std::int64_t>(
      static_cast<std::int64_t>(std::llround(o.seconds * options.rig.fps)),
      static_cast<std::int64_t>(std::floor(motion.Duration() * options.rig.fps)) + 1);
  sim::StudioSimulation simulation(person, motion, options);
  const fs::path partial = folder.parent_path() / "session.partial";
  fs::remove_all(partial);
  fs::remove_all(folder);
  fs::create_directories(folder.parent_path());
  Progress progress("render " + clip, static_cast<std::size_t>(simulation.num_frames()));
  const sim::SimulationSummary summary = sim::WriteSimulatedSession(simulation, partial, &progress);
  progress.Done();
  fs::rename(partial, folder);
  std::printf("  rendered %lld frame sets in %.1f s: %s\n",
              static_cast<long long>(summary.frame_sets), summary.seconds, folder.string().c_str());
  return folder;
}

// The template of `shape` in `pose`, rasterised into a camera's image.
cv::Mat RasteriseTemplate(const Camera& camera, const Mesh& mesh, const Vertices& posed) {
  cv::Mat mask(camera.intrinsics.height, camera.intrinsics.width, CV_8UC1, cv::Scalar(0));
  std::vector<cv::Point> pixels(posed.rows());
  std::vector<bool> visible(posed.rows());
  for (int v = 0; v < posed.rows(); ++v) {
    Eigen::Vector2d pixel;
    visible[v] = camera.Project(posed.row(v).transpose(), &pixel);
    pixels[v] = cv::Point(static_cast<int>(std::lround(pixel.x() * 4)),
                          static_cast<int>(std::lround(pixel.y() * 4)));
  }
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (!visible[a] || !visible[b] || !visible[c]) continue;
    const cv::Point corners[3] = {pixels[a], pixels[b], pixels[c]};
    cv::fillConvexPoly(mask, corners, 3, cv::Scalar(255), cv::LINE_8, 2);  // 2 fractional bits
  }
  return mask;
}

// Per view, the mean IoU over the frames of the fitted template against the
// session's true silhouettes; returns the worst view's.
double TemplateIouMin(const SessionReader& session, const TemplateBody& body,
                      const std::vector<FrameReport>& reports) {
  const Calibration calibration = ReadCalibration(session.calibration_file());
  const int views = static_cast<int>(calibration.cameras.size());
  std::vector<double> sum(views, 0.0);
  std::vector<int> count(views, 0);
  for (std::size_t k = 0; k < reports.size(); k += 5) {  // every 5th frame: enough for a mean
    const Vertices posed = body.Pose(reports[k].pose);
    for (int c = 0; c < views; ++c) {
      if (session.FindFrame(c, reports[k].frame_index) < 0) continue;
      const cv::Mat truth = session.ReadGroundTruthMask(c, reports[k].frame_index);
      const cv::Mat fitted =
          RasteriseTemplate(calibration.cameras[c], body.zero_pose_mesh(), posed);
      const double inter = cv::countNonZero(truth & fitted);
      const double uni = cv::countNonZero(truth | fitted);
      sum[c] += uni > 0 ? inter / uni : 1.0;
      ++count[c];
    }
  }
  double worst = 1.0;
  for (int c = 0; c < views; ++c)
    if (count[c] > 0) worst = std::min(worst, sum[c] / count[c]);
  return worst;
}

// Looking at the fit: for the first, middle and last frame, in cam0 and
// cam2, the true silhouette in grey and the fitted template's in red (both:
// pink; template only: red; silhouette only: grey) as
// DIR/CLIP_PERFORMER_camC_fF.png.
void WriteOverlays(const fs::path& folder, const std::string& name, const SessionReader& session,
                   const TemplateBody& body, const std::vector<FrameReport>& reports) {
  if (reports.empty()) return;
  fs::create_directories(folder);
  const Calibration calibration = ReadCalibration(session.calibration_file());
  for (std::size_t k : {std::size_t{0}, reports.size() / 2, reports.size() - 1}) {
    const Vertices posed = body.Pose(reports[k].pose);
    for (int c : {0, 2}) {
      if (c >= static_cast<int>(calibration.cameras.size())) continue;
      if (session.FindFrame(c, reports[k].frame_index) < 0) continue;
      const cv::Mat truth = session.ReadGroundTruthMask(c, reports[k].frame_index);
      const cv::Mat fitted =
          RasteriseTemplate(calibration.cameras[c], body.zero_pose_mesh(), posed);
      cv::Mat image(truth.size(), CV_8UC3, cv::Scalar(0, 0, 0));
      image.setTo(cv::Scalar(110, 110, 110), truth);
      image.setTo(cv::Scalar(60, 60, 255), fitted & ~truth);
      image.setTo(cv::Scalar(170, 140, 255), fitted & truth);
      const fs::path file = folder / (name + "_cam" + std::to_string(c) + "_f" +
                                      std::to_string(reports[k].frame_index) + ".png");
      WriteImageFile(file, image);
    }
  }
}

TrackSessionResult TrackCase(const BenchOptions& o, const fs::path& session, const fs::path& out,
                             const std::vector<std::string>& cameras) {
  TrackSessionJob job;
  job.tracker.threads = o.threads;
  job.tracker.max_iterations = o.max_iterations;
  job.session = session;
  job.output_folder = out;
  job.cameras = cameras;
  job.overwrite = true;
  job.show_progress = true;
  return RunTrackSession(job);
}

CaseResult RunCase(const BenchOptions& o, const std::string& clip, const std::string& performer) {
  std::printf("%s / %s\n", clip.c_str(), performer.c_str());
  std::fflush(stdout);
  CaseResult r;
  r.clip = clip;
  r.performer = performer;
  const fs::path session = EnsureSession(o, clip, performer);
  const TrackSessionResult tracked = TrackCase(o, session, session.parent_path() / "track", {});
  r.frames = tracked.frames;
  r.lost = tracked.lost;
  if (tracked.joint_error) {
    r.mpjpe_mm = tracked.joint_error->mean_mm;
    r.max_mm = tracked.joint_error->worst_frame_mm;
  }
  r.fps = tracked.frames / std::max(1e-9, tracked.tracking_seconds);
  r.cores = 25.0 * tracked.tracking_cpu_seconds / std::max<std::int64_t>(1, tracked.frames);
  const TemplateBody body(tracked.shape.skeleton, tracked.shape.girths);
  const SessionReader reader(session);
  r.iou_min = TemplateIouMin(reader, body, tracked.reports);
  if (!o.overlays.empty())
    WriteOverlays(o.overlays, CaseName(o, clip, performer), reader, body, tracked.reports);
  std::printf(
      "  %lld frames, %lld lost: MPJPE %.1f mm, worst frame %.1f mm, worst joint %.1f mm; "
      "template IoU (worst view) %.3f; %.2f frames/s, %.2f cores at 25 fps\n",
      static_cast<long long>(r.frames), static_cast<long long>(r.lost), r.mpjpe_mm, r.max_mm,
      tracked.joint_error ? tracked.joint_error->worst_joint_mm : NAN, r.iou_min, r.fps, r.cores);
  if (o.one_view_off && o.cameras > 1) {
    std::vector<std::string> others;
    for (int c = 1; c < o.cameras; ++c) others.push_back("cam" + std::to_string(c));
    const TrackSessionResult off =
        TrackCase(o, session, session.parent_path() / "track_no_cam0", others);
    if (off.joint_error) r.one_view_off_mm = off.joint_error->mean_mm;
    std::printf("  cam0 left out: MPJPE %.1f mm, worst frame %.1f mm\n", r.one_view_off_mm,
                off.joint_error ? off.joint_error->worst_frame_mm : NAN);
  }
  std::fflush(stdout);
  return r;
}

int Run(const BenchOptions& o) {
  CheckOutputLocation(o.cache, "--cache");
  if (!o.overlays.empty()) CheckOutputLocation(o.overlays, "--overlays");
  if (o.clips.empty() || o.performers.empty()) throw InputError("--clips/--performers: empty");
  for (const std::string& clip : o.clips) {
    if (clip != "walk" && !fs::exists(MocapFile(clip))) {
      throw InputError("--clips: '" + clip + "' is not 'walk' nor a clip in " +
                       (fs::path(SCANIMATE_SHARED_DATA) / "mocap").string());
    }
  }
  std::vector<CaseResult> results;
  for (std::size_t i = 0; i < o.clips.size(); ++i)
    results.push_back(RunCase(o, o.clips[i], o.performers[i % o.performers.size()]));
  auto quoted = [](const std::string& text) { return "\"" + text + "\""; };
  std::printf(
      "{\"clips\": %s, \"performers\": %s, \"mpjpe_mm\": %s, \"max_mm\": %s, \"iou_min\": %s, "
      "\"fps\": %s, \"cores_at_25fps\": %s, \"one_view_off_mpjpe_mm\": %s, \"lost\": %s}\n",
      JsonArray(results, [&](const CaseResult& r) { return quoted(r.clip); }).c_str(),
      JsonArray(results, [&](const CaseResult& r) { return quoted(r.performer); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.mpjpe_mm, "%.1f"); })
          .c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.max_mm, "%.1f"); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.iou_min, "%.4f"); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.fps, "%.2f"); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.cores, "%.3f"); }).c_str(),
      JsonArray(results, [](const CaseResult& r) { return JsonNumber(r.one_view_off_mm, "%.1f"); })
          .c_str(),
      JsonArray(results, [](const CaseResult& r) { return std::to_string(r.lost); }).c_str());
  return 0;
}

}  // namespace
}  // namespace scanimate::tracking

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::tracking::BenchOptions o;
  const char* tmp = std::getenv("TMPDIR");
  o.cache = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / "scanimate_bench_track";
  bool quick = false;
  std::string clip;
  CLI::App cli("The tracker on simulated sessions against their ground truth", "bench_track");
  cli.add_flag("--quick", quick,
               "One case: the walk, 1 s, 4 cameras at 320x240, tall_slim (smoke test)");
  cli.add_option("--clips", o.clips,
                 "Clips, comma-separated: walk and CMU clip names in ../shared/data/mocap "
                 "(default: walk,12_03_walk,131_01_start_walk_stop,60_10_salsa)")
      ->delimiter(',');
  cli.add_option("--clip", clip, "Only this clip (with the first performer)");
  cli.add_option("--performers", o.performers,
                 "Performers, comma-separated; clip i goes with performer i (default: "
                 "tall_slim,short_heavy,child,makehuman:heavy_male)")
      ->delimiter(',');
  cli.add_option("--seconds", o.seconds, "Length of every clip, s")
      ->check(FiniteNumber(0.2, 600))
      ->capture_default_str();
  cli.add_option("--width", o.width, "Image width")->check(BoundedCount(16, 1920));
  cli.add_option("--height", o.height, "Image height")->check(BoundedCount(16, 1200));
  cli.add_option("--cameras", o.cameras, "Cameras on the circle")->check(BoundedCount(1, 64));
  cli.add_option("--triangles", o.triangles, "Generated performers' triangles")
      ->check(BoundedCount(20000, 500000));
  cli.add_option("--cache", o.cache, "Folder of the rendered sessions (reused)")
      ->capture_default_str();
  cli.add_option("--drop-rate", o.drop_rate,
                 "Fault: chance each camera frame is lost (issue 11's fault case: 0.01)")
      ->check(FiniteNumber(0.0, 0.5));
  cli.add_option("--jitter-ms", o.jitter_ms,
                 "Fault: host timestamp jitter, +- ms (issue 11's fault case: 3)")
      ->check(FiniteNumber(0.0, 20.0));
  cli.add_option("--threads", o.threads, "The tracker's threads")
      ->check(BoundedCount(1, scanimate::app::kMaxThreads))
      ->capture_default_str();
  cli.add_option("--max-iterations", o.max_iterations,
                 "The tracker's solver iterations per frame (rounds of 8: TrackerOptions)")
      ->check(BoundedCount(1, 1000))
      ->capture_default_str();
  cli.add_option("--overlays", o.overlays,
                 "Write the fitted template over the true silhouettes (PNG) into this folder");
  bool no_one_view_off = false;
  cli.add_flag("--no-one-view-off", no_one_view_off, "Skip the run with cam0 left out");
  return ParseAndRun(cli, argc, argv, [&] {
    if (no_one_view_off) o.one_view_off = false;
    if (quick) {
      o.clips = {"walk"};
      o.performers = {"tall_slim"};
      o.seconds = 1;
      o.cameras = 4;
      o.width = 320;
      o.height = 240;
      o.triangles = 20000;
    }
    if (!clip.empty()) o.clips = {clip};
    return scanimate::tracking::Run(o);
  });
}
