// Hostile inputs of `scanimate track`: the offline command on the shared
// 2-camera session (hostile.h) with one thing wrong, and track.yaml through
// `scanimate track --config`, which must refuse each at start-up with exit 2.
#include <algorithm>
#include <cctype>

#include "hostile.h"
#include "scanimate/core/camera.h"

namespace scanimate::hostile {
namespace {

using Options = std::vector<std::pair<std::string, std::string>>;

const std::pair<const char*, const char*> kBadNumbers[] = {
    {"Nan", "nan"}, {"Inf", "inf"}, {"Overflow", "1e400"}, {"Garbage", "12abc"}};

std::vector<Case> TrackCases() {
  const std::vector<std::string> track = {"track", "{in}/session", "--out", "out", "--quiet"};
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    cases.push_back(
        MakeCase(std::move(name), With(track, with), std::move(files), std::move(message)));
    return cases.back();
  };
  for (const char* option : {"--frames", "--shape-frames", "--max-iterations", "--threads"}) {
    for (const auto& [name, value] : kBadNumbers) {
      // "--shape-frames" -> "ShapeFrames".
      std::string row;
      for (const char* c = option + 2; *c != '\0'; ++c) {
        if (*c == '-') continue;
        row += row.empty() || c[-1] == '-' ? static_cast<char>(std::toupper(*c)) : *c;
      }
      add(row + name, {{option, value}}, {option});
    }
  }
  add("ThreadsHuge", {{"--threads", "100000"}}, {"--threads"});
  add("RestPoseUnknown", {{"--rest-pose", "handstand"}}, {"'handstand' is not one of a, t"});
  add("CamerasUnknown", {{"--cameras", "cam0,cam7"}}, {"--cameras", "cam7"});
  add("CamerasTwice", {{"--cameras", "cam0,cam0"}}, {"--cameras", "twice"});
  add("ShapeMissing", {{"--shape", "none.json"}}, {"none.json"});
  add("ShapeGarbage", {{"--shape", "shape.json"}}, {"shape.json"}, {{"shape.json", "{\"version"}});
  add("OutInProc", {{"--out", "/proc/x"}}, {"--out"});
  add("OutUnderAFile", {{"--out", "afile/out"}}, {"--out"}, {{"afile", "x"}});
  add("SessionMissing", {}, {"missing"}).args = {"track", "missing", "--out", "out"};
  add("NoOut", {}, {"--out"}).args = {"track", "{in}/session"};
  add("CalibrationGarbage", {}, {"calibration.yaml"}).prepare = [](const Places& p) {
    fs::copy(p.inputs / "session", p.work / "s", fs::copy_options::recursive);
    Write(p.work / "s/calibration.yaml", "%YAML:1.0\ncameras: [\n");
  };
  cases.back().args = {"track", "s", "--out", "out"};
  cases.back().may_create = {"s"};
  add("CalibrationOneCameraTooFew", {}, {"calibration.yaml", "1 camera(s)"}).prepare =
      [](const Places& p) {
        fs::copy(p.inputs / "session", p.work / "s", fs::copy_options::recursive);
        Calibration calibration = ReadCalibration(p.work / "s/calibration.yaml");
        calibration.cameras.resize(1);
        WriteCalibration(p.work / "s/calibration.yaml", calibration);
      };
  cases.back().args = {"track", "s", "--out", "out"};
  cases.back().may_create = {"s"};
  return cases;
}

// track.yaml through `scanimate track --config`: refused before it runs.
std::vector<Case> TrackConfigCases() {
  std::vector<Case> cases;
  const std::string base =
      "calibration: \"{in}/session/calibration.yaml\"\n"
      "publish: \"tcp://127.0.0.1:*\"\ncontrol: \"tcp://127.0.0.1:*\"\n";
  const auto add = [&](std::string name, const std::string& text,
                       std::vector<std::string> message) -> Case& {
    cases.push_back(MakeCase(std::move(name), {"track", "--config", "track.yaml"},
                             {{"track.yaml", text}}, std::move(message)));
    return cases.back();
  };
  add("UnknownKey", base + "subscrbe: x\n", {"track.yaml:4: subscrbe: unknown key"});
  add("CalibrationMissingKey", "name: t\n", {"calibration: missing"});
  add("CalibrationFileMissing", "calibration: none.yaml\n", {"none.yaml"});
  add("SubscribeWildcardPort", base + "subscribe: \"tcp://127.0.0.1:*\"\n",
      {"subscribe: 'tcp://127.0.0.1:*': the port"});
  add("SubscribeHostName", base + "subscribe: tcp://localhost:5550\n", {"'localhost'"});
  add("PublishPortHuge", "calibration: x\npublish: tcp://127.0.0.1:99999\n", {"publish:"});
  add("NonLoopbackWithoutKeys", base + "subscribe: tcp://10.0.0.9:5550\n",
      {"security.secret_key: needed"});
  add("FpsNan", base + "sync:\n  fps: .nan\n", {"sync.fps", "not a finite number"});
  add("BudgetNegative", base + "tracker:\n  frame_budget_ms: -1\n", {"tracker.frame_budget_ms"});
  add("ThreadsHuge", base + "tracker:\n  threads: 100000\n", {"tracker.threads"});
  add("ShapeGarbage", base + "shape: shape.json\n", {"shape.json"})
      .files.push_back({"shape.json", "[1, 2"});
  add("RepeatedKey", base + "name: a\nname: b\n", {"name: appears twice"});
  add("NotYaml", "calibration: [\n", {"track.yaml"});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Track, HostileTest, ::testing::ValuesIn(TrackCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(TrackConfig, HostileTest, ::testing::ValuesIn(TrackConfigCases()),
                         CaseName);

}  // namespace
}  // namespace scanimate::hostile
