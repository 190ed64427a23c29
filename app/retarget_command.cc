// scanimate retarget: transfer a template motion onto a scan, offline.
#include <map>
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
  // Names map straight onto the option enums; CLI11 rejects any other value
  // with a usage error naming the option and the choices.
  const std::map<std::string, RetargetMethod> methods{{"fast", RetargetMethod::kFast},
                                                      {"direct", RetargetMethod::kDirect}};
  const std::map<std::string, FillReducingOrdering> orderings{
      {"auto", FillReducingOrdering::kAuto},
      {"amd", FillReducingOrdering::kAmd},
      {"metis", FillReducingOrdering::kMetis}};
  const std::map<std::string, TranslationMode> translations{
      {"markers", TranslationMode::kMarkerCentroid}, {"none", TranslationMode::kNone}};
  sub->add_option("--method", job->options.method,
                  "fast, or direct (the paper's per-frame solves); default fast")
      ->transform(CLI::CheckedTransformer(methods, CLI::ignore_case))
      ->option_text("fast|direct");
  sub->add_option("--ordering", job->options.ordering, "Fill-reducing ordering; default auto")
      ->transform(CLI::CheckedTransformer(orderings, CLI::ignore_case))
      ->option_text("auto|amd|metis");
  sub->add_option("--translation", job->options.translation,
                  "markers (follow the marker centroid) or none (rotations only); default "
                  "markers")
      ->transform(CLI::CheckedTransformer(translations, CLI::ignore_case))
      ->option_text("markers|none");
  sub->add_option("--body-scale", job->options.body_scale,
                  "Target/template size ratio for translation; 0 = bounding-box diagonals")
      ->capture_default_str();
  sub->add_option("--threads", job->options.num_threads, "Threads; 0 = all cores")
      ->capture_default_str();
  sub->add_flag("--overwrite", job->overwrite, "Replace earlier output in the folder");
  sub->add_flag("--quiet", *quiet, "No progress output");

  return [=]() {
    job->format = ParseFrameFormat(*format);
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
                 result.frames, job->options.method == RetargetMethod::kFast ? "fast" : "direct",
                 result.median_frame_ms, result.p95_frame_ms, result.total_seconds);
    spdlog::info("wrote {} files to {}", result.outputs.size(), job->output_folder.string());
    return kExitOk;
  };
}

}  // namespace scanimate::app
