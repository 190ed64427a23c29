// scanimate retarget: transfer a template motion onto a scan, offline.
#include <memory>

#include <unistd.h>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/retarget/offline.h"

namespace scanimate::app {

CommandRunner AddRetargetCommand(CLI::App& app) {
  auto job = std::make_shared<OfflineRetargetJob>();
  auto format = std::make_shared<std::string>("ply");
  auto method = std::make_shared<std::string>("fast");
  auto ordering = std::make_shared<std::string>("auto");
  auto translation = std::make_shared<std::string>("markers");
  auto quiet = std::make_shared<bool>(false);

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
  sub->add_option("--format", *format, "Output: obj | ply (one file per frame) | pc2")
      ->capture_default_str();
  sub->add_option("--method", *method, "fast | direct (the paper's per-frame solves)")
      ->capture_default_str();
  sub->add_option("--ordering", *ordering, "Fill-reducing ordering: auto | amd | metis")
      ->capture_default_str();
  sub->add_option("--translation", *translation,
                  "markers (follow the marker centroid) | none (rotations only)")
      ->capture_default_str();
  sub->add_option("--body-scale", job->options.body_scale,
                  "Target/template size ratio for translation; 0 = bounding-box diagonals")
      ->capture_default_str();
  sub->add_option("--threads", job->options.num_threads, "Threads; 0 = all cores")
      ->capture_default_str();
  sub->add_flag("--overwrite", job->overwrite, "Replace earlier output in the folder");
  sub->add_flag("--quiet", *quiet, "No progress output");

  return [=]() {
    job->format = ParseFrameFormat(*format);
    if (*method == "fast") {
      job->options.method = RetargetMethod::kFast;
    } else if (*method == "direct") {
      job->options.method = RetargetMethod::kDirect;
    } else {
      throw InputError("--method: unknown \"" + *method + "\" (expected fast or direct)");
    }
    if (*ordering == "auto") {
      job->options.ordering = FillReducingOrdering::kAuto;
    } else if (*ordering == "amd") {
      job->options.ordering = FillReducingOrdering::kAmd;
    } else if (*ordering == "metis") {
      job->options.ordering = FillReducingOrdering::kMetis;
    } else {
      throw InputError("--ordering: unknown \"" + *ordering + "\" (expected auto, amd or metis)");
    }
    if (*translation == "markers") {
      job->options.translation = TranslationMode::kMarkerCentroid;
    } else if (*translation == "none") {
      job->options.translation = TranslationMode::kNone;
    } else {
      throw InputError("--translation: unknown \"" + *translation +
                       "\" (expected markers or none)");
    }
    std::string why;
    if (!job->options.IsValid(&why)) throw InputError("retarget options: " + why);
    job->show_progress = !*quiet;

    const OfflineRetargetResult result = RunOfflineRetarget(*job);
    const auto& setup = result.setup;
    if (!setup.warnings.empty()) spdlog::warn("target mesh: {}", setup.warnings);
    spdlog::info(
        "target: {} vertices, {} triangles; {} markers; {} ordering (tried: {}); "
        "factorisation {:.2f} s",
        setup.target_vertices, setup.target_triangles, setup.markers, setup.ordering,
        setup.orderings_tried, setup.factor_seconds);
    spdlog::info("{} frames, {} method: median {:.2f} ms, p95 {:.2f} ms per frame; {:.1f} s in all",
                 result.frames, *method, result.median_frame_ms, result.p95_frame_ms,
                 result.total_seconds);
    spdlog::info("wrote {} files to {}", result.outputs.size(), job->output_folder.string());
    return kExitOk;
  };
}

}  // namespace scanimate::app
