// scanimate session info|check|export: its options (command_line.h).
#include "cli_checks.h"
#include "command_line.h"

namespace scanimate::app {

void AddSessionOptions(CLI::App& app, SessionCommandOptions* o) {
  CLI::App* sub = app.add_subcommand("session", "Look at a recorded session (docs/sessions.md)");
  sub->require_subcommand(1);
  CLI::App* info =
      sub->add_subcommand("info", "Cameras, frames, gaps, drops and size of a session");
  CLI::App* check = sub->add_subcommand("check", "Read and verify every frame of a session");
  CLI::App* exported =
      sub->add_subcommand("export", "Write a camera's frames as PNG files or FFV1 video (.mkv)");
  for (auto [command, action] :
       {std::pair{info, SessionAction::kInfo}, std::pair{check, SessionAction::kCheck},
        std::pair{exported, SessionAction::kExport}}) {
    command->add_option("SESSION", o->session, "The session folder")->required();
    command->parse_complete_callback([o, action = action] { o->action = action; });
  }
  check->add_option("--max-errors", o->max_errors, "Damaged frames to list (the rest are counted)")
      ->capture_default_str()
      ->check(BoundedCount(1, 1'000'000));
  check->add_flag("--quiet", o->quiet, "No progress output");
  exported->add_option("--camera", o->camera, "The camera: its name or rig index")->required();
  exported
      ->add_option("--out", o->out,
                   "Folder to create for <frame_index>.png (and masks/), or FILE.mkv (FFV1)")
      ->required();
  exported->add_flag("--quiet", o->quiet, "No progress output");
}

}  // namespace scanimate::app
