// PerformerShape and its file, shape.json (docs/tracking.md).
#include <cmath>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>

#include "scanimate/core/error.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {
namespace {

// The BodyShape fields by their file names, in declaration order.
std::array<std::pair<const char*, double BodyShape::*>, 16> SkeletonFields() {
  return {{
      {"hip_half_width", &BodyShape::hip_half_width},
      {"hip_drop", &BodyShape::hip_drop},
      {"pelvis_length", &BodyShape::pelvis_length},
      {"abdomen_length", &BodyShape::abdomen_length},
      {"chest_length", &BodyShape::chest_length},
      {"head_length", &BodyShape::head_length},
      {"shoulder_half_width", &BodyShape::shoulder_half_width},
      {"shoulder_height", &BodyShape::shoulder_height},
      {"upper_arm_length", &BodyShape::upper_arm_length},
      {"forearm_length", &BodyShape::forearm_length},
      {"hand_length", &BodyShape::hand_length},
      {"thigh_length", &BodyShape::thigh_length},
      {"shank_length", &BodyShape::shank_length},
      {"ankle_height", &BodyShape::ankle_height},
      {"foot_length", &BodyShape::foot_length},
      {"heel_length", &BodyShape::heel_length},
  }};
}

[[noreturn]] void Fail(const std::filesystem::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

double ReadNumber(const std::filesystem::path& file, const nlohmann::json& value,
                  const std::string& key) {
  if (!value.is_number()) Fail(file, "key \"" + key + "\": expected a number, got " + value.dump());
  const double number = value.get<double>();
  if (!std::isfinite(number)) Fail(file, "key \"" + key + "\": not a finite number");
  return number;
}

}  // namespace

bool PerformerShape::IsValid(std::string* why) const {
  return skeleton.IsValid(why) && girths.IsValid(why);
}

void WritePerformerShape(const std::filesystem::path& file, const PerformerShape& shape) {
  std::string why;
  if (!shape.IsValid(&why)) throw std::invalid_argument("WritePerformerShape: " + why);
  nlohmann::ordered_json json;
  json["version"] = 1;
  nlohmann::ordered_json skeleton = nlohmann::ordered_json::object();
  for (const auto& [name, field] : SkeletonFields()) skeleton[name] = shape.skeleton.*field;
  json["skeleton"] = std::move(skeleton);
  nlohmann::ordered_json girths = nlohmann::ordered_json::object();
  for (int bone = 0; bone < kNumBones; ++bone) {
    const SegmentGirth& g = shape.girths.bone[bone];
    girths[std::string(BoneName(bone))] = {g.near_width, g.near_thickness, g.far_width,
                                           g.far_thickness};
  }
  json["girths"] = std::move(girths);
  // Through a temporary file renamed into place: a crash never leaves a
  // half-written shape under the final name.
  const std::filesystem::path temporary(file.string() + ".tmp");
  {
    std::ofstream out(temporary);
    if (!out) Fail(file, "cannot open " + temporary.string() + " for writing");
    out << json.dump(2) << '\n';
    if (!out) Fail(file, "write failed");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, file, ec);
  if (ec) Fail(file, "cannot rename the temporary file into place: " + ec.message());
}

PerformerShape ReadPerformerShape(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) Fail(file, "cannot open");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& error) {
    Fail(file, std::string("malformed JSON: ") + error.what());
  }
  if (!json.is_object()) Fail(file, "expected a JSON object");
  if (!json.contains("version")) Fail(file, "missing key \"version\"");
  if (!json["version"].is_number_integer() || json["version"].get<long long>() != 1)
    Fail(file, "key \"version\": expected 1, got " + json["version"].dump());

  PerformerShape shape;
  if (!json.contains("skeleton") || !json["skeleton"].is_object())
    Fail(file, "key \"skeleton\": expected an object of bone lengths");
  const nlohmann::json& skeleton = json["skeleton"];
  for (const auto& [name, field] : SkeletonFields()) {
    const std::string key = std::string("skeleton.") + name;
    if (!skeleton.contains(name)) Fail(file, "missing key \"" + key + "\"");
    const double value = ReadNumber(file, skeleton[name], key);
    if (!(value > 0.0) || !(value < 3.0))
      Fail(file, "key \"" + key + "\": must be in (0, 3) m, got " + skeleton[name].dump());
    shape.skeleton.*field = value;
  }
  for (const auto& [name, value] : skeleton.items()) {
    bool known = false;
    for (const auto& [field_name, field] : SkeletonFields()) known = known || name == field_name;
    if (!known) Fail(file, "key \"skeleton." + name + "\": unknown");
  }

  if (!json.contains("girths") || !json["girths"].is_object())
    Fail(file, "key \"girths\": expected an object of per-bone girths");
  const nlohmann::json& girths = json["girths"];
  for (int bone = 0; bone < kNumBones; ++bone) {
    const std::string name(BoneName(bone));
    const std::string key = "girths." + name;
    if (!girths.contains(name)) Fail(file, "missing key \"" + key + "\"");
    const nlohmann::json& row = girths[name];
    if (!row.is_array() || row.size() != 4)
      Fail(file,
           "key \"" + key + "\": expected [near_width, near_thickness, far_width, far_thickness]");
    double values[4];
    for (int i = 0; i < 4; ++i) {
      const std::string element = key + "[" + std::to_string(i) + "]";
      values[i] = ReadNumber(file, row[i], element);
      if (!(values[i] > 0.0) || !(values[i] < 1.0))
        Fail(file, "key \"" + element + "\": must be in (0, 1) m, got " + row[i].dump());
    }
    shape.girths.bone[bone] = {values[0], values[1], values[2], values[3]};
  }
  for (const auto& [name, value] : girths.items()) {
    const int bone = BoneFromName(name);
    if (bone < 0 || BoneName(bone) != name) Fail(file, "key \"girths." + name + "\": unknown bone");
  }
  return shape;
}

}  // namespace scanimate::tracking
