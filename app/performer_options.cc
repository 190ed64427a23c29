#include "performer_options.h"

#include <cstdlib>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"

namespace scanimate::app {
namespace {

// The MakeHuman folder: --makehuman-dir, else $SCANIMATE_SHARED_DATA/makehuman.
std::filesystem::path MakeHumanFolder(const PerformerChoice& choice) {
  if (!choice.makehuman_dir.empty()) return choice.makehuman_dir;
  if (const char* shared = std::getenv("SCANIMATE_SHARED_DATA"))
    return std::filesystem::path(shared) / "makehuman";
  throw InputError("--performer makehuman:...: give --makehuman-dir (the MakeHuman data folder)");
}

}  // namespace

void AddPerformerOptions(CLI::App* command, PerformerChoice* choice) {
  command
      ->add_option(
          "--performer", choice->performer,
          "average | tall_slim | short_heavy | child | makehuman:RECIPE (heavy_male, slim_female, "
          "tall_muscular_male) | FILE.obj/.ply (a body standing y up, metres, in --rest-pose)")
      ->capture_default_str();
  command
      ->add_option("--triangles", choice->triangles, "Generated body's triangles (20000..500000)")
      ->capture_default_str();
  command
      ->add_option("--rest-pose", choice->rest_pose,
                   "Generated body's rest pose: a (A-pose) or t (T-pose)")
      ->capture_default_str();
  command->add_option("--performer-seed", choice->seed, "Random variation of the preset (0: none)")
      ->capture_default_str();
  command->add_option(
      "--makehuman-dir", choice->makehuman_dir,
      "MakeHuman data folder for makehuman:RECIPE (default: $SCANIMATE_SHARED_DATA/makehuman)");
  command
      ->add_option("--makehuman-subdivisions", choice->makehuman_subdivisions,
                   "Loop steps on the MakeHuman body")
      ->capture_default_str();
}

sim::Person MakePerformer(const PerformerChoice& choice) {
  constexpr std::string_view kMakeHuman = "makehuman:";
  if (choice.performer.rfind(kMakeHuman, 0) == 0) {
    if (choice.makehuman_subdivisions < 0 || choice.makehuman_subdivisions > 3) {
      throw InputError("--makehuman-subdivisions must be in 0..3");
    }
    const std::string recipe = choice.performer.substr(kMakeHuman.size());
    return sim::BakeMakeHumanPerson(MakeHumanFolder(choice), sim::MakeHumanRecipeByName(recipe),
                                    choice.makehuman_subdivisions);
  }
  if (choice.rest_pose != "a" && choice.rest_pose != "t")
    throw InputError("--rest-pose: expected a or t");
  const sim::RestPose rest_pose =
      choice.rest_pose == "t" ? sim::RestPose::kTPose : sim::RestPose::kAPose;
  // A mesh file: a scanned body standing in its rest pose.
  const std::filesystem::path file(choice.performer);
  if (file.has_extension() && (file.extension() == ".obj" || file.extension() == ".ply")) {
    return sim::SkinScannedBody(ReadMesh(file), rest_pose, file.string());
  }
  sim::PersonOptions options;
  options.preset = sim::ParsePersonPreset(choice.performer);
  options.seed = choice.seed;
  options.target_triangles = choice.triangles;
  if (choice.rest_pose != "a" && choice.rest_pose != "t")
    throw InputError("--rest-pose: expected a or t");
  options.rest_pose = choice.rest_pose == "t" ? sim::RestPose::kTPose : sim::RestPose::kAPose;
  std::string why;
  if (!options.IsValid(&why)) throw InputError("--performer/--triangles: " + why);
  return sim::GeneratePerson(options);
}

}  // namespace scanimate::app
