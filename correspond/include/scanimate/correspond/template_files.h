#pragma once
// Where the correspondence tools find a template: `--template T` names a
// session (its ground truth) or what `scanimate track` wrote (the same two
// files at the top of its output folder).
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate::correspond {

struct LabelledTemplate {
  Mesh reference;           // template_reference.obj
  std::vector<int> labels;  // per triangle, its bone
  std::filesystem::path reference_file;
  std::filesystem::path labels_file;
};

// Reads both files. Throws InputError naming `option` and the folder when it
// is neither a session nor a tracker output, and the file at fault when one
// is unreadable or the labels do not fit the mesh.
LabelledTemplate LoadTemplate(const std::filesystem::path& folder, const std::string& option);

}  // namespace scanimate::correspond
