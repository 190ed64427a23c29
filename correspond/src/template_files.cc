#include "scanimate/correspond/template_files.h"

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/session.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::correspond {

LabelledTemplate LoadTemplate(const std::filesystem::path& folder, const std::string& option) {
  LabelledTemplate result;
  if (std::filesystem::exists(folder / "session.yaml")) {
    const SessionReader session(folder);
    result.reference_file = session.GroundTruthPath("template_reference.obj");
    result.labels_file = session.GroundTruthPath("template_labels.json");
  } else {
    result.reference_file = folder / "template_reference.obj";
    result.labels_file = folder / "template_labels.json";
    if (!std::filesystem::exists(result.reference_file)) {
      throw InputError(option + ": '" + folder.string() +
                       "' is neither a session (no session.yaml) nor the output of "
                       "scanimate track (no template_reference.obj)");
    }
  }
  result.reference = ReadMesh(result.reference_file);
  result.labels = tracking::ReadTemplateLabels(result.labels_file);
  if (result.labels.size() != static_cast<std::size_t>(result.reference.F.rows())) {
    throw InputError(result.labels_file.string() + ": " + std::to_string(result.labels.size()) +
                     " labels for the " + std::to_string(result.reference.F.rows()) +
                     " triangles of " + result.reference_file.string());
  }
  return result;
}

}  // namespace scanimate::correspond
