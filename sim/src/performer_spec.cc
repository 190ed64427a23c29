#include "scanimate/sim/performer_spec.h"

#include <cstdlib>
#include <string_view>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"

namespace scanimate::sim {
namespace {

// The MakeHuman folder: the spec's, else $SCANIMATE_SHARED_DATA/makehuman.
std::filesystem::path MakeHumanFolder(const PerformerSpec& spec) {
  if (!spec.makehuman_dir.empty()) return spec.makehuman_dir;
  if (const char* shared = std::getenv("SCANIMATE_SHARED_DATA"))
    return std::filesystem::path(shared) / "makehuman";
  throw InputError("--performer makehuman:...: give --makehuman-dir (the MakeHuman data folder)");
}

}  // namespace

Person MakePerformer(const PerformerSpec& spec) {
  constexpr std::string_view kMakeHuman = "makehuman:";
  if (spec.performer.rfind(kMakeHuman, 0) == 0) {
    if (spec.makehuman_subdivisions < 0 || spec.makehuman_subdivisions > 3) {
      throw InputError("--makehuman-subdivisions must be in 0..3");
    }
    MakeHumanRecipe recipe;
    try {
      recipe = MakeHumanRecipeByName(spec.performer.substr(kMakeHuman.size()));
    } catch (const InputError& error) {
      throw InputError(std::string("--performer: ") + error.what());
    }
    return BakeMakeHumanPerson(MakeHumanFolder(spec), recipe, spec.makehuman_subdivisions);
  }
  // A mesh file: a scanned body standing in its rest pose.
  const std::filesystem::path file(spec.performer);
  if (file.has_extension() && (file.extension() == ".obj" || file.extension() == ".ply")) {
    return SkinScannedBody(ReadMesh(file), spec.rest_pose, file.string());
  }
  PersonOptions options;
  try {
    options.preset = ParsePersonPreset(spec.performer);
  } catch (const InputError& error) {
    throw InputError(std::string("--performer: ") + error.what() +
                     " (or makehuman:RECIPE, or a FILE.obj/.ply)");
  }
  options.seed = spec.seed;
  options.target_triangles = spec.triangles;
  options.rest_pose = spec.rest_pose;
  std::string why;
  if (!options.IsValid(&why)) throw InputError("--performer/--triangles: " + why);
  return GeneratePerson(options);
}

}  // namespace scanimate::sim
