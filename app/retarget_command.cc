// scanimate retarget: transfer a template motion onto a scan, offline.
#include <atomic>
#include <cstring>
#include <memory>

#include <signal.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "cli_checks.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/output_location.h"
#include "scanimate/retarget/offline.h"

namespace scanimate::app {
namespace {

// Set by SIGTERM/SIGINT: the job stops before its next frame and removes its
// staging folder (a handler may only set a flag).
std::atomic<bool> retarget_stop{false};
volatile sig_atomic_t retarget_stop_signal = 0;

void RequestRetargetStop(int signal_number) {
  retarget_stop_signal = signal_number;
  retarget_stop.store(true);
}

}  // namespace

CommandRunner AddRetargetCommand(CLI::App& app) {
  auto job = std::make_shared<retarget::OfflineRetargetJob>();
  auto quiet = std::make_shared<bool>(false);
  using retarget::FillReducingOrdering;
  using retarget::FrameFormat;
  using retarget::RetargetMethod;
  using retarget::TranslationMode;

  CLI::App* sub = app.add_subcommand(
      "retarget", "Transfer a template motion onto a target scan (paper section 4)");
  sub->add_option("--template-ref", job->template_reference,
                  "Template in its reference pose (OBJ/PLY)")
      ->required();
  sub->add_option("--template-poses", job->template_poses,
                  "Posed template: folder of OBJ/PLY frames (sorted by name) or a PC2 file")
      ->required();
  sub->add_option("--target", job->target, "Target scan (OBJ/PLY)")->required();
  sub->add_option("--correspondences", job->correspondences,
                  "Marker pairs, JSON (docs/correspondences.md)")
      ->required();
  sub->add_option("--out", job->output_folder, "Output folder")->required();
  AddChoice(sub, "--format", job->format,
            {{"ply", FrameFormat::kPly}, {"obj", FrameFormat::kObj}, {"pc2", FrameFormat::kPc2}},
            "Output: obj | ply (one file per frame) | pc2; default ply");
  AddChoice(sub, "--method", job->options.method,
            {{"fast", RetargetMethod::kFast}, {"direct", RetargetMethod::kDirect}},
            "fast, or direct (the paper's per-frame solves); default fast");
  AddChoice(sub, "--ordering", job->options.ordering,
            {{"auto", FillReducingOrdering::kAuto},
             {"amd", FillReducingOrdering::kAmd},
             {"metis", FillReducingOrdering::kMetis}},
            "Fill-reducing ordering; default auto");
  AddChoice(sub, "--translation", job->options.translation,
            {{"markers", TranslationMode::kMarkerCentroid}, {"none", TranslationMode::kNone}},
            "markers (follow the marker centroid) or none (rotations only); default markers");
  sub->add_option("--body-scale", job->options.body_scale,
                  "Target/template size ratio for translation; 0 = bounding-box diagonals")
      ->check(FiniteNumber(0, retarget::RetargetOptions::kMaxBodyScale))
      ->capture_default_str();
  sub->add_option("--threads", job->options.num_threads, "Threads; 0 = all cores")
      ->check(BoundedCount(0, kMaxThreads))
      ->capture_default_str();
  sub->add_flag("--overwrite", job->overwrite, "Replace earlier output in the folder");
  sub->add_flag("--quiet", *quiet, "No progress output");

  return [=]() {
    std::string why;
    if (!job->options.IsValid(&why)) throw InputError("retarget options: " + why);
    CheckOutputLocation(job->output_folder, "--out");
    job->show_progress = !*quiet;

    struct sigaction action {};
    action.sa_handler = RequestRetargetStop;
    sigemptyset(&action.sa_mask);
    sigaction(SIGTERM, &action, nullptr);
    sigaction(SIGINT, &action, nullptr);
    job->stop = &retarget_stop;

    retarget::OfflineRetargetResult result;
    try {
      result = RunOfflineRetarget(*job);
    } catch (const retarget::OfflineRetargetStopped& e) {
      const int signal_number = retarget_stop_signal;
      spdlog::error("retarget: {} ({}); {}", signal_number == SIGINT ? "interrupted" : "terminated",
                    strsignal(signal_number), e.what());
      return 128 + signal_number;
    }
    const auto& setup = result.setup;
    if (!setup.warnings.empty()) spdlog::warn("target mesh: {}", setup.warnings);
    spdlog::info(
        "target: {} vertices, {} triangles; {} markers; {} ordering (tried: {}); "
        "factorisation {:.2f} s",
        setup.target_vertices, setup.target_triangles, setup.markers, setup.ordering,
        setup.orderings_tried, setup.factor_seconds);
    spdlog::info("{} frames, {} method: median {:.2f} ms, p95 {:.2f} ms per frame; {:.1f} s in all",
                 result.frames, job->options.method == RetargetMethod::kFast ? "fast" : "direct",
                 result.median_frame_ms, result.p95_frame_ms, result.total_seconds);
    spdlog::info("wrote {} files to {}", result.outputs.size(), job->output_folder.string());
    return kExitOk;
  };
}

}  // namespace scanimate::app
