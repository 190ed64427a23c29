// scanimate retarget: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddRetargetOptions(CLI::App& app, RetargetCommandOptions* o) {
  retarget::OfflineRetargetJob* job = &o->job;
  using retarget::FillReducingOrdering;
  using retarget::FrameFormat;
  using retarget::PositionConstraints;
  using retarget::RetargetMethod;
  using retarget::TranslationMode;

  CLI::App* sub = app.add_subcommand(
      "retarget",
      "Transfer a template motion onto a target scan (paper section 4), or run the retarget "
      "daemon (--config)");
  sub->add_option("--template-ref", job->template_reference,
                  "Template in its reference pose (OBJ/PLY)");
  sub->add_option("--template-poses", job->template_poses,
                  "Posed template: folder of OBJ/PLY frames (sorted by name) or a PC2 file");
  sub->add_option("--target", job->target, "Target scan (OBJ/PLY)");
  sub->add_option("--correspondences", job->correspondences,
                  "Marker pairs, JSON (docs/correspondences.md)");
  sub->add_option("--out", job->output_folder, "Output folder");
  sub->add_option("--config", o->config,
                  "Run the retarget daemon: retarget.yaml (docs/retargetd.md); the offline "
                  "options are then not used");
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
            "markers (follow the marker centroid) or none (rotations only); default markers; "
            "only with --constraints none");
  sub->add_option("--body-scale", job->options.body_scale,
                  "Target/template size ratio for translation; 0 = bounding-box diagonals")
      ->check(FiniteNumber(0, retarget::RetargetOptions::kMaxBodyScale))
      ->capture_default_str();
  AddChoice(sub, "--constraints", job->options.constraints,
            {{"markers", PositionConstraints::kMarkers}, {"none", PositionConstraints::kNone}},
            "markers (marked scan triangles follow their template triangles' rigid motion; "
            "--translation is then not used) or none (the paper's method); default markers");
  sub->add_option("--constraint-weight", job->options.constraint_weight,
                  "Weight of the marker constraints, relative to the Laplacian's mean diagonal")
      ->check(FiniteNumber(0, retarget::RetargetOptions::kMaxConstraintWeight))
      ->capture_default_str();
  sub->add_option("--threads", job->options.num_threads, "Threads; 0 = all cores")
      ->check(BoundedCount(0, kMaxThreads))
      ->capture_default_str();
  sub->add_flag("--overwrite", job->overwrite, "Replace earlier output in the folder");
  sub->add_flag("--quiet", o->quiet, "No progress output");
  sub->add_flag("--profile", o->profile, "Print the per-phase medians of the frames");
}

}  // namespace scanimate::app
