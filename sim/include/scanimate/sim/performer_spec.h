#pragma once
// Which performer to simulate, as a user names it (`scanimate sim` and
// `scanimate scan` --performer ...): a generated preset, a MakeHuman recipe or
// a scanned mesh file, turned into a skinned body (people.h).
#include <cstdint>
#include <filesystem>
#include <string>

#include "scanimate/sim/people.h"

namespace scanimate::sim {

struct PerformerSpec {
  // A preset name (ParsePersonPreset), "makehuman:RECIPE"
  // (MakeHumanRecipeByName) or a mesh file FILE.obj / FILE.ply (a body
  // standing y up, metres, in `rest_pose`).
  std::string performer = "average";
  int triangles = 50000;                  // generated bodies only
  RestPose rest_pose = RestPose::kAPose;  // generated and scanned bodies
  std::uint32_t seed = 0;                 // random variation of a preset (0: none)
  // MakeHuman data folder; empty: $SCANIMATE_SHARED_DATA/makehuman.
  std::filesystem::path makehuman_dir;
  int makehuman_subdivisions = 1;  // Loop steps on the MakeHuman body, 0..3
};

// The body `spec` names. Throws InputError naming the option at fault
// (--performer, --triangles, --makehuman-subdivisions, --makehuman-dir) or
// the file.
Person MakePerformer(const PerformerSpec& spec);

}  // namespace scanimate::sim
