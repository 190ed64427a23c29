// scripts/bench correspond: how well the suggested markers retarget, against
// the true ones (issue 16). The scan is a simulated performer whose true
// correspondence to the template is known (the same bones label both), in
// its rest pose and posed at a frame of a CMU clip; the template is the
// session's. Each marker set retargets the session's true template motion,
// and the result is compared with the performer's true posed body (the
// retarget bench's metric, retarget_workload.h). Inputs are cached like the
// retarget bench's.
//
//   bench_correspond [--clips NAME,...] [--frames N] [--posed-frame K] [--cache DIR]
//
// Last line: {"cases": [...], "markers": [...], "true_mean_mm": [...],
// "suggested_mean_mm": [...], "ratio": [...], "same_bone": [...],
// "unsure": [...], "suggest_s": [...]}; the goal is a ratio of at most 1.2.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "bench_cli.h"
#include "retarget_workload.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/correspond/suggest.h"
#include "scanimate/retarget/retargeter.h"
#include "scanimate/tracking/skeleton.h"

namespace fs = std::filesystem;
using namespace scanimate;
using namespace scanimate::retarget;
using namespace scanimate::retarget::bench;

namespace {

struct Options {
  std::vector<std::string> clips = {"12_03_walk", "60_10_salsa", "131_01_start_walk_stop"};
  int frames = 120;
  int posed_frame = 40;
  correspond::SuggestOptions suggest;
  fs::path cache;
};

struct CaseResult {
  std::string name;
  int markers = 0;
  double true_mean_mm = NAN, suggested_mean_mm = NAN, same_bone = NAN, suggest_s = NAN;
  int unsure = 0;
};

// Mean vertex error (mm) of `markers` retargeting frames [from, end) of the
// take onto `target` (standing as the template does in `reference`).
double MeanError(const SimulatedTake& take, const Mesh& reference, const Mesh& target,
                 const Correspondences& markers, int from) {
  Retargeter retargeter(target, reference, markers);
  Vertices out;
  double sum = 0;
  long count = 0;
  const int end =
      static_cast<int>(std::min(take.template_poses.size(), take.performer_poses.size()));
  for (int frame = from; frame < end; ++frame) {
    retargeter.Deform(take.template_poses[frame], &out);
    sum += 1e3 * (out - take.performer_poses[frame]).rowwise().norm().sum();
    count += out.rows();
  }
  return count ? sum / static_cast<double>(count) : NAN;
}

// The first true pair on each of head, hands, feet and pelvis: what a
// studio clicks as anchors.
Correspondences Anchors(const Correspondences& truth, const std::vector<int>& template_labels) {
  using tracking::Bone;
  Correspondences anchors;
  for (Bone bone : {Bone::kHead, Bone::kLeftHand, Bone::kRightHand, Bone::kLeftFoot,
                    Bone::kRightFoot, Bone::kPelvis}) {
    for (const auto& pair : truth.pairs) {
      if (template_labels[pair.template_triangle] == static_cast<int>(bone)) {
        anchors.pairs.push_back(pair);
        break;
      }
    }
  }
  return anchors;
}

CaseResult RunCase(const std::string& name, const SimulatedTake& take, const Mesh& reference,
                   const Mesh& target, const std::vector<int>& target_labels, bool with_anchors,
                   int from, const correspond::SuggestOptions& options) {
  CaseResult r;
  r.name = name;
  // The true markers are found where the two bodies coincide by
  // construction, in the rest pose (the template is built on the
  // performer's skeleton), and hold in any pose: triangle indices do not
  // change when a body moves.
  const LabelledScan rest{take.performer_rest, target_labels};
  const Correspondences truth =
      SuggestMarkers(take.template_reference, take.template_labels, rest, 96);
  const correspond::ArticulatedTemplate body(reference, take.template_labels,
                                             "template_labels.json");
  const auto start = std::chrono::steady_clock::now();
  const correspond::Suggestion suggestion = correspond::SuggestCorrespondences(
      body, target, with_anchors ? Anchors(truth, take.template_labels) : Correspondences{},
      options, "suggested");
  r.suggest_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const Correspondences& suggested = suggestion.correspondences;
  r.markers = static_cast<int>(suggested.pairs.size());
  r.unsure = static_cast<int>(suggestion.unsure.size());
  int same = 0;
  for (const auto& pair : suggested.pairs)
    same += take.template_labels[pair.template_triangle] == target_labels[pair.target_triangle];
  r.same_bone = suggested.pairs.empty() ? NAN : static_cast<double>(same) / suggested.pairs.size();
  r.true_mean_mm = MeanError(take, reference, target, truth, from);
  r.suggested_mean_mm = MeanError(take, reference, target, suggested, from);
  std::fprintf(stderr,
               "%-28s %3d markers (%d unsure), same bone %.0f %%, suggested in %.1f s: "
               "true markers %.1f mm, suggested %.1f mm (%.2fx)\n",
               name.c_str(), r.markers, r.unsure, 100 * r.same_bone, r.suggest_s, r.true_mean_mm,
               r.suggested_mean_mm, r.suggested_mean_mm / r.true_mean_mm);
  return r;
}

int Run(const Options& o) {
  CheckOutputLocation(o.cache, "--cache");
  std::vector<CaseResult> cases;
  for (const std::string& clip : o.clips) {
    SessionSpec spec;
    spec.clip = clip;
    const SimulatedTake take = LoadTake(o.cache, spec, o.frames);
    if (o.posed_frame >= static_cast<int>(take.performer_poses.size())) {
      throw InputError("--posed-frame: " + std::to_string(o.posed_frame) + " is past the " +
                       std::to_string(take.performer_poses.size()) + " frames of " + clip);
    }
    // The performer's own rest body: a scan in the template's rest pose.
    cases.push_back(RunCase(clip + " rest pose", take, take.template_reference, take.performer_rest,
                            take.performer_labels, false, 0, o.suggest));
    // The performer caught mid-motion (a statue): six anchors place the
    // template. The template's reference is its pose at that frame, and the
    // motion is retargeted from there.
    const Mesh posed_reference{take.template_poses[o.posed_frame], take.template_reference.F};
    const Mesh posed_scan{take.performer_poses[o.posed_frame], take.performer_rest.F};
    cases.push_back(RunCase(clip + " frame " + std::to_string(o.posed_frame) + ", 6 anchors", take,
                            posed_reference, posed_scan, take.performer_labels, true, o.posed_frame,
                            o.suggest));
  }
  using scanimate::bench::JsonArray;
  using scanimate::bench::JsonNumber;
  std::printf(
      "{\"cases\": %s, \"markers\": %s, \"true_mean_mm\": %s, \"suggested_mean_mm\": %s, "
      "\"ratio\": %s, \"same_bone\": %s, \"unsure\": %s, \"suggest_s\": %s}\n",
      JsonArray(cases, [](const CaseResult& r) { return "\"" + r.name + "\""; }).c_str(),
      JsonArray(cases, [](const CaseResult& r) { return std::to_string(r.markers); }).c_str(),
      JsonArray(cases, [](const CaseResult& r) { return JsonNumber(r.true_mean_mm, "%.2f"); })
          .c_str(),
      JsonArray(cases, [](const CaseResult& r) { return JsonNumber(r.suggested_mean_mm, "%.2f"); })
          .c_str(),
      JsonArray(cases,
                [](const CaseResult& r) {
                  return JsonNumber(r.suggested_mean_mm / r.true_mean_mm, "%.3f");
                })
          .c_str(),
      JsonArray(cases, [](const CaseResult& r) { return JsonNumber(r.same_bone, "%.3f"); }).c_str(),
      JsonArray(cases, [](const CaseResult& r) { return std::to_string(r.unsure); }).c_str(),
      JsonArray(cases, [](const CaseResult& r) {
        return JsonNumber(r.suggest_s, "%.2f");
      }).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  const char* tmp = std::getenv("TMPDIR");
  o.cache = fs::path(tmp && *tmp ? tmp : "/tmp") / "scanimate_bench_retarget";
  CLI::App cli{"Suggested correspondences against the true ones, by their retarget error"};
  cli.add_option("--clips", o.clips, "CMU clips in ../shared/data/mocap, or walk (generated)")
      ->delimiter(',')
      ->capture_default_str();
  cli.add_option("--frames", o.frames, "Frames of the clip retargeted")
      ->check(scanimate::bench::BoundedCount(2, 100000))
      ->capture_default_str();
  cli.add_option("--posed-frame", o.posed_frame, "The frame the posed scan is caught at")
      ->check(scanimate::bench::BoundedCount(0, 100000))
      ->capture_default_str();
  cli.add_option("--rounds", o.suggest.rounds, "The suggestion's ICP rounds")
      ->check(scanimate::bench::BoundedCount(0, 100))
      ->capture_default_str();
  cli.add_option("--samples", o.suggest.samples, "The suggestion's points per direction and round")
      ->check(scanimate::bench::BoundedCount(10, 1000000))
      ->capture_default_str();
  cli.add_option("--cache", o.cache,
                 "Folder of the generated sessions (shared with bench_retarget)")
      ->capture_default_str();
  return scanimate::bench::ParseAndRun(cli, argc, argv, [&] { return Run(o); });
}
