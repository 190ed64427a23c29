// Hostile inputs of the capture side: acquire.yaml (through `scanimate
// acquire`, which must refuse every one at start-up with exit 2, never run),
// `scanimate record`, calibration.yaml (through `record --calibration`) and
// session folders (through `scan --template` and the replay:// camera).
#include <opencv2/imgproc.hpp>

#include "../testing/format_one_session.h"  // tests/ is not on this suite's path
#include "hostile.h"
#include "scanimate/core/image_codec.h"

namespace scanimate::hostile {
namespace {

using Options = std::vector<std::pair<std::string, std::string>>;

const std::pair<const char*, const char*> kBadNumbers[] = {
    {"Nan", "nan"}, {"Inf", "inf"}, {"Overflow", "1e400"}, {"Garbage", "12abc"}};

// A valid acquire.yaml: one camera replaying the shared 32x24 session (a
// replay needs no renderer and records 2 frames in well under a second) and
// its plate, both endpoints on loopback ports the system picks. Lines 1..7;
// a key appended after it is on line 8.
const std::string kConfig =
    "host: hostile\n"
    "publish: \"tcp://127.0.0.1:*\"\n"
    "control: \"tcp://127.0.0.1:*\"\n"
    "cameras:\n"
    "  - name: cam0\n"
    "    uri: \"replay://{in}/session?camera=0&rate=fast\"\n"
    "    background: \"{in}/plate.png\"\n";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("no '" + from + "' in the base config");
  return text.replace(at, from.size(), to);
}

// The line of kConfig that holds `from`, replaced by `to` (or deleted).
std::string ConfigLine(const std::string& from, const std::string& to) {
  const std::size_t at = kConfig.find(from);
  if (at == std::string::npos) throw std::logic_error("no '" + from + "' in the base config");
  const std::size_t start = kConfig.rfind('\n', at) + 1;
  const std::size_t end = kConfig.find('\n', at) + 1;
  std::string text = kConfig;
  return text.replace(start, end - start, to.empty() ? "" : to + "\n");
}

std::string ConfigWithCamera(const std::string& camera_lines) { return kConfig + camera_lines; }

// A plate of another size than the camera's frames.
void WritePlate(const fs::path& file, int width, int height) {
  cv::Mat plate(height, width, CV_8UC3, cv::Scalar(40, 80, 120));
  WriteImageFile(file, plate);
}

// A one-camera calibration.yaml (docs/calibration.md) with the given R.
std::string Calibration(const std::string& r = "1., 0., 0., 0., 1., 0., 0., 0., 1.",
                        int camera_count = 1) {
  const auto matrix = [](int rows, int cols, const std::string& data) {
    return " !!opencv-matrix\n         rows: " + std::to_string(rows) +
           "\n         cols: " + std::to_string(cols) + "\n         dt: d\n         data: [ " +
           data + " ]\n";
  };
  return "%YAML:1.0\n---\nversion: 1\ncamera_count: " + std::to_string(camera_count) +
         "\ncamera_names:\n   - cam0\ncameras:\n   -\n      name: cam0\n"
         "      image_width: 32\n      image_height: 24\n      K:" +
         matrix(3, 3, "30., 0., 16., 0., 30., 12., 0., 0., 1.") +
         "      distortion:" + matrix(1, 5, "0., 0., 0., 0., 0.") + "      R:" + matrix(3, 3, r) +
         "      t:" + matrix(3, 1, "0., 0., 3.");
}

// ---------------------------------------------------------------- acquire.yaml

std::vector<Case> AcquireCases() {
  std::vector<Case> cases;
  const auto add = [&](std::string name, const std::string& config,
                       std::vector<std::string> message) -> Case& {
    cases.push_back(MakeCase(std::move(name), {"acquire", "--config", "acquire.yaml"},
                             {{"acquire.yaml", config}}, std::move(message)));
    cases.back().timeout_s = 15;  // a daemon that accepted the config runs until killed
    return cases.back();
  };
  // The file itself.
  Case& missing = add("ConfigMissing", kConfig, {"missing.yaml"});
  missing.args = {"acquire", "--config", "missing.yaml"};
  Case& folder = add("ConfigIsAFolder", kConfig, {"folder.yaml"});
  folder.args = {"acquire", "--config", "folder.yaml"};
  folder.files.push_back({"folder.yaml/", ""});
  add("ConfigEmpty", "", {"acquire.yaml"});
  add("ConfigGarbage", std::string("\x89PNG\r\n\x1a\n\0\0\x01\xff{[:", 16), {"acquire.yaml"});
  add("ConfigNotAMap", "- a\n- b\n", {"acquire.yaml"});
  add("ConfigTruncated", kConfig.substr(0, kConfig.find("    uri") + 12), {"acquire.yaml"});
  // YAML syntax and structure.
  add("UnterminatedQuote", ConfigLine("host:", "host: \"hostile"), {"acquire.yaml"}).forbidden = {
      "missing"};
  add("DuplicateKey", kConfig + "host: other\n", {"acquire.yaml", "host"});
  add("DuplicateCameraKey", ConfigWithCamera("    uri: \"sim://?camera=0\"\n"),
      {"acquire.yaml", "cameras[0].uri"});
  add("UnknownKey", kConfig + "hots: x\n", {"acquire.yaml", "hots"});
  add("UnknownCameraKey", ConfigWithCamera("    exposure: 100\n"), {"cameras[0].exposure"});
  add("ValueErrorNamesItsLine", kConfig + "watchdog_interval_s: -1\n",
      {"acquire.yaml:8", "watchdog_interval_s"});
  add("WrongType", kConfig + "preview: 3\n", {"preview"});
  // Endpoints: refused at start-up, naming the key.
  for (const auto& [name, endpoint] :
       std::vector<std::pair<std::string, std::string>>{{"PortTooLarge", "tcp://127.0.0.1:99999"},
                                                        {"PortNegative", "tcp://127.0.0.1:-1"},
                                                        {"PortZero", "tcp://127.0.0.1:0"},
                                                        {"PortGarbage", "tcp://127.0.0.1:abc"},
                                                        {"Garbage", "garbage"},
                                                        {"Empty", ""},
                                                        {"Localhost", "tcp://localhost:5550"}}) {
    add("Publish" + name, ConfigLine("publish:", "publish: \"" + endpoint + "\""), {"publish"})
        .forbidden = {"CURVE is on", "No such device"};
  }
  add("ControlPortTooLarge", ConfigLine("control:", "control: \"tcp://127.0.0.1:99999\""),
      {"control"});
  add("ControlGarbage", ConfigLine("control:", "control: garbage"), {"control"}).forbidden = {
      "CURVE is on"};
  // Security.
  add("CurveWithoutSecretKey", kConfig + "security:\n  mode: curve\n", {"security.secret_key"})
      .forbidden = {"secret_key_file"};
  add("SecurityModeUnknown", kConfig + "security:\n  mode: maybe\n", {"security.mode"});
  // The key files, named: both keys given, so the config gets past the
  // check that each is there.
  const auto curve = [](const std::string& secret, const std::string& clients) {
    return kConfig + "security:\n  mode: curve\n  secret_key: " + secret +
           "\n  authorised_keys: " + clients + "\n";
  };
  add("SecretKeyFileMissing", curve("missing.key_secret", "clients"), {"missing.key_secret"})
      .files.push_back({"clients/", ""});
  Case& garbage =
      add("SecretKeyFileGarbage", curve("bad.key_secret", "clients"), {"bad.key_secret"});
  garbage.files.push_back({"bad.key_secret", "metadata\ncurve\n    secret-key = \"not a key\"\n"});
  garbage.files.push_back({"clients/", ""});
  // ZeroMQ's CURVE test pair (RFC 26), so the secret key reads and the
  // missing folder is what is named.
  add("AuthorisedKeysFolderMissing", curve("server.key_secret", "noclients"), {"noclients"})
      .files.push_back(
          {"server.key_secret",
           "metadata\ncurve\n    public-key = \"Yne@$w-vo<fVvi]a<NY6T1ed:M$fCG*[IaLV{hID\"\n"
           "    secret-key = \"D:)Q[IlAW!ahhC2ac:9*A}h:p?([4%wOTJ%JR%cs\"\n"});
  // Background plates: checked at start-up, naming cameras[i].background.
  add("BackgroundWrongSize", ConfigLine("background:", "    background: small.png"),
      {"cameras[0].background"})
      .prepare = [](const Places& p) { WritePlate(p.work / "small.png", 16, 12); };
  add("BackgroundMissing", ConfigLine("background:", "    background: nope.png"), {"nope.png"});
  add("BackgroundNotAnImage", ConfigLine("background:", "    background: text.png"), {"text.png"})
      .files.push_back({"text.png", "not an image"});
  add("BackgroundTruncated", ConfigLine("background:", "    background: cut.png"), {"cut.png"})
      .prepare = [](const Places& p) {
    const std::string png = Text(p.inputs / "plate.png");
    Write(p.work / "cut.png", png.substr(0, png.size() / 2));
  };
  add("BackgroundKeyMissing", ConfigLine("background:", ""), {"cameras[0].background"});
  // Numbers: non-finite, out of range, negative counts.
  // Every kind of bad number for one key, one kind each for the others.
  for (const auto& [name, value] : kBadNumbers) {
    add(std::string("Watchdog") + name, kConfig + "watchdog_interval_s: " + value + "\n",
        {"watchdog_interval_s"});
  }
  add("ExposureNan", ConfigWithCamera("    exposure_us: .nan\n"), {"cameras[0].exposure_us"});
  add("FrameRateOverflow", ConfigWithCamera("    frame_rate: 1e400\n"), {"cameras[0].frame_rate"});
  add("GainInf", ConfigWithCamera("    gain_db: -inf\n"), {"cameras[0].gain_db"});
  add("WidthNegative", ConfigWithCamera("    width: -32\n    height: 24\n"), {"cameras[0].width"});
  add("WidthHuge", ConfigWithCamera("    width: 99999999999\n    height: 24\n"),
      {"cameras[0].width"});
  add("RigIndexTooLarge", ConfigWithCamera("    rig_index: 300\n"), {"cameras[0].rig_index"});
  add("PreviewMaxSideNegative", kConfig + "preview:\n  max_side: -1\n", {"preview.max_side"});
  add("PreviewQualityHuge", kConfig + "preview:\n  quality: 1000\n", {"preview.quality"});
  // Enums.
  add("TriggerUnknown", ConfigWithCamera("    trigger: sometimes\n"), {"cameras[0].trigger"});
  add("SilhouetteMethodUnknown", kConfig + "silhouette:\n  method: magic\n", {"silhouette.method"});
  add("MaskEncodingUnknown", kConfig + "silhouette:\n  mask_encoding: jpeg\n",
      {"silhouette.mask_encoding"});
  // Cameras.
  add("CamerasEmpty",
      ConfigLine("cameras:", "cameras: []").substr(0, kConfig.find("cameras:") + 12), {"cameras"});
  add("CameraNameTwice",
      kConfig +
          "  - name: cam0\n    uri: \"sim://?camera=0\"\n    background: \"{in}/plate.png\"\n",
      {"cameras[1].name"});
  add("CameraNameEmpty", ConfigLine("name:", "  - name: \"\""), {"cameras[0].name"});
  add("CameraUriUnknownScheme", ConfigLine("uri:", "    uri: \"foo://x\""), {"foo://x"});
  add("CameraUriEmpty", ConfigLine("uri:", "    uri: \"\""), {"cameras[0].uri"});
  add("SimUriUnknownKey", ConfigLine("uri:", "    uri: \"sim://?camera=0&bogus=1\""), {"bogus"});
  add("SimUriWidthNan", ConfigLine("uri:", "    uri: \"sim://?camera=0&width=nan\""), {"width"});
  add("SimUriTrianglesHuge",
      ConfigLine("uri:", "    uri: \"sim://?camera=0&cameras=1&triangles=999999999\""),
      {"triangles"});
  add("ReplayMissingSession", ConfigLine("uri:", "    uri: \"replay:///nonexistent/s?camera=0\""),
      {"/nonexistent/s"});
  add("ReplayCameraOutOfRange", ConfigLine("uri:", "    uri: \"replay://{in}/session?camera=7\""),
      {"camera"});
  return cases;
}

// ---------------------------------------------------------------- record

const std::vector<std::string> kRecord = {"record",   "--config", "acquire.yaml",   "--out", "sess",
                                          "--frames", "2",        "--no-disk-check"};

std::vector<Case> RecordCases() {
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    files.push_back({"acquire.yaml", kConfig});
    cases.push_back(
        MakeCase(std::move(name), With(kRecord, with), std::move(files), std::move(message)));
    cases.back().timeout_s = 20;
    return cases.back();
  };
  for (const auto& [name, value] : kBadNumbers)
    add(std::string("Duration") + name, {{"--duration", value}}, {"--duration"});
  add("FramesNan", {{"--frames", "nan"}}, {"--frames"});
  add("DurationNegative", {{"--duration", "-1"}}, {"--duration"});
  add("FramesNegative", {{"--frames", "-2"}}, {"--frames"});
  add("FramesHuge", {{"--frames", "100000000000000"}}, {"--frames"});
  add("OutInProc", {{"--out", "/proc/x"}}, {"--out"});
  add("OutEmpty", {{"--out", ""}}, {"--out"});
  add("OutUnderAFile", {{"--out", "afile/sess"}}, {"--out"}, {{"afile", "x"}});
  add("OutPathTooLong", {{"--out", std::string(5000, 'a')}}, {"--out"});
  add("OutNonEmptyFolder", {{"--out", "full"}}, {"full"}, {{"full/something", "x"}});
  add("ConfigMissing", {{"--config", "missing.yaml"}}, {"missing.yaml"});
  add("BackgroundWrongSize", {{"--config", "small.yaml"}}, {"cameras[0].background"},
      {{"small.yaml", ConfigLine("background:", "    background: small.png")}})
      .prepare = [](const Places& p) { WritePlate(p.work / "small.png", 16, 12); };
  add("CameraFailsAtStart", {{"--config", "bad.yaml"}}, {"foo://x"},
      {{"bad.yaml", ConfigLine("uri:", "    uri: \"foo://x\"")}});
  // A replayed frame damaged mid-recording (cam0's second): the other camera
  // records on and the session is kept, but it lacks that frame, so the run
  // exits 2 naming the frame (docs/acquire.md).
  Case& damaged =
      add("ReplayFrameDamaged", {{"--config", "two.yaml"}},
          {"incomplete", "cam0", "s/cam0/frames/000001.png"},
          {{"two.yaml", Replace(kConfig, "{in}/session?camera=0", "{case}/s?camera=0") +
                            "  - name: cam1\n    uri: \"replay://{case}/s?camera=1&rate=fast\"\n"
                            "    background: \"{in}/plate.png\"\n"}});
  damaged.prepare = [](const Places& p) {
    fs::copy(p.inputs / "session", p.work / "s", fs::copy_options::recursive);
    test_support::RewriteAsFormatOne(p.work / "s");  // one frame, one file
    const fs::path frame = p.work / "s/cam0/frames/000001.png";
    const std::string png = Text(frame);
    Write(frame, png.substr(0, png.size() / 2));
  };
  damaged.may_create = {"sess"};
  damaged.verify = [](const Places& p) {
    // Every good frame is in the session: cam0's first, both of cam1's.
    const std::string session = Text(p.work / "sess/session.yaml");
    EXPECT_NE(session.find("finished: true"), std::string::npos) << session;
    EXPECT_NE(session.find("cam0: 1\n"), std::string::npos) << session;
    EXPECT_NE(session.find("cam1: 2\n"), std::string::npos) << session;
  };
  return cases;
}

// ---------------------------------------------------------------- calibration.yaml

std::vector<Case> CalibrationCases() {
  std::vector<Case> cases;
  // `record --calibration FILE` must read FILE before storing it.
  const auto add = [&](std::string name, const std::string& calibration,
                       std::vector<std::string> message) -> Case& {
    cases.push_back(MakeCase(std::move(name), With(kRecord, {{"--calibration", "cal.yaml"}}),
                             {{"acquire.yaml", kConfig}, {"cal.yaml", calibration}},
                             std::move(message)));
    cases.back().timeout_s = 20;
    return cases.back();
  };
  add("Missing", "", {"missing.yaml"}).args = With(kRecord, {{"--calibration", "missing.yaml"}});
  add("Empty", "", {"cal.yaml"});
  add("Truncated", Calibration().substr(0, Calibration().size() * 2 / 3), {"cal.yaml"});
  add("NotARotation", Calibration("2., 0., 0., 0., 2., 0., 0., 0., 2."),
      {"cal.yaml", "cameras[0].R"});
  add("RotationNan", Calibration("nan, 0., 0., 0., 1., 0., 0., 0., 1."),
      {"cal.yaml", "cameras[0].R"});
  add("CameraCountMismatch",
      Calibration().replace(Calibration().find("camera_count: 1"), 15, "camera_count: 4"),
      {"cal.yaml", "camera_count"});
  add("APng", "", {"cal.png"}).args = With(kRecord, {{"--calibration", "cal.png"}});
  cases.back().prepare = [](const Places& p) {
    fs::copy_file(p.inputs / "plate.png", p.work / "cal.png");
  };
  add("IsAFolder", "", {"calfolder"}).args = With(kRecord, {{"--calibration", "calfolder"}});
  cases.back().files.push_back({"calfolder/", ""});
  // Read with yaml-cpp, not OpenCV's parser: each mistake is FILE:LINE: KEY.
  add("DuplicateKey",
      Replace(Calibration(), "image_height: 24", "image_height: 24\n      image_height: 48"),
      {"cal.yaml:12", "cameras[0].image_height", "twice"});
  add("UnterminatedQuote", Replace(Calibration(), "name: cam0", "name: \"cam0"), {"cal.yaml"})
      .forbidden = {"missing"};
  add("MatrixDataCountWrong", Replace(Calibration(), "0., 0., 3.", "0., 3."),
      {"cal.yaml", "cameras[0].t.data", "holds 2 numbers"});
  add("MatrixHugeDeclared",
      Replace(Calibration(), "rows: 3\n         cols: 1", "rows: 100000\n         cols: 100000"),
      {"cal.yaml", "cameras[0].t"});
  add("VersionUnknown", Replace(Calibration(), "version: 1", "version: 7"),
      {"cal.yaml:3", "version"});
  add("NameNotListed", Replace(Calibration(), "   - cam0", "   - cam9"),
      {"cal.yaml", "cameras[0].name", "cam9"});
  add("NulBytes", std::string("%YAML:1.0\n---\nversion: 1\0\n", 26), {"cal.yaml", "NUL"});
  // The input on which OpenCV's own reader looped forever (fuzz_calibration).
  add("OpenCvReaderLoop", "", {"cal.yaml"}).prepare = [](const Places& p) {
    fs::copy_file(fs::path(SCANIMATE_SOURCE_DIR) /
                      "tests/fuzz/corpus/calibration/regression-opencv-reader-loops-3",
                  p.work / "cal.yaml", fs::copy_options::overwrite_existing);
  };
  return cases;
}

// ---------------------------------------------------------------- session folders

std::vector<Case> SessionCases() {
  std::vector<Case> cases;
  // A copy of the valid session (without ground truth, so a `scan --template`
  // that gets past reading the session still fails without writing a scan),
  // changed by `damage`.
  const auto add = [&](std::string name, std::function<void(const fs::path&)> damage,
                       std::vector<std::string> message) -> Case& {
    cases.push_back(MakeCase(std::move(name), {"scan", "--out", "out", "--template", "s"}, {},
                             std::move(message)));
    cases.back().prepare = [damage](const Places& p) {
      fs::copy(p.inputs / "session", p.work / "s", fs::copy_options::recursive);
      fs::remove_all(p.work / "s/groundtruth");
      damage(p.work / "s");
    };
    return cases.back();
  };
  const auto yaml = [](const std::string& from, const std::string& to) {
    return [from, to](const fs::path& s) {
      Write(s / "session.yaml", Replace(Text(s / "session.yaml"), from, to));
    };
  };
  add("SessionYamlMissing", [](const fs::path& s) { fs::remove(s / "session.yaml"); },
      {"session.yaml"});
  add("SessionYamlEmpty", [](const fs::path& s) { Write(s / "session.yaml", ""); },
      {"session.yaml"});
  add("SessionYamlTruncated",
      [](const fs::path& s) {
        const std::string text = Text(s / "session.yaml");
        Write(s / "session.yaml", text.substr(0, text.find("cameras:") + 14));
      },
      {"session.yaml"});
  add("FormatVersionUnknown", yaml("format_version: 2", "format_version: 3"), {"format_version"});
  add("DuplicateKey", yaml("fps: 25", "fps: 25\nfps: 50"), {"session.yaml", "fps"});
  add("UnterminatedQuote", yaml("rig: ", "rig: \"unterminated "), {"session.yaml"}).forbidden = {
      "missing"};
  add("WidthNegative", yaml("width: 32", "width: -32"), {"width"});
  add("WidthHuge", yaml("width: 32", "width: 99999999999"), {"width"});
  add("FpsNan", yaml("fps: 25", "fps: .nan"), {"fps"});
  add("FpsOverflow", yaml("fps: 25", "fps: 1e400"), {"fps"});
  add("PixelFormatUnknown", yaml("pixel_format: bgr8", "pixel_format: rgb48"), {"pixel_format"});
  add("CamerasEmpty", yaml("  - cam0\n  - cam1", "  []"), {"camera"});
  add("CameraFolderMissing", [](const fs::path& s) { fs::remove_all(s / "cam1"); }, {"cam1"});
  add("TimestampsMalformed",
      [](const fs::path& s) {
        Write(s / "cam0/timestamps.csv",
              "frame_index,device_timestamp_ns,"
              "host_timestamp_ns,chunk,offset,frame_bytes,mask_bytes\n0,abc,1,0,0,1,0\n");
      },
      {"timestamps.csv", ":2"});
  add("TimestampsNotIncreasing",
      [](const fs::path& s) {
        Write(s / "cam0/timestamps.csv",
              "frame_index,device_timestamp_ns,host_timestamp_ns,chunk,offset,frame_bytes,"
              "mask_bytes\n1,0,1,0,0,1,0\n0,1,2,0,0,1,0\n");
      },
      {"timestamps.csv", "does not increase"});
  // The warnings docs/sessions.md promises: a partial last line, finished: false.
  add("WarnsOfPartialLineAndUnfinished",
      [](const fs::path& s) {
        Write(s / "cam0/timestamps.csv", Text(s / "cam0/timestamps.csv") + "2,8000");
        Write(s / "session.yaml",
              Replace(Text(s / "session.yaml"), "finished: true", "finished: false"));
      },
      {"timestamps.csv", "partial", "finished"});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(AcquireYaml, HostileTest, ::testing::ValuesIn(AcquireCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Record, HostileTest, ::testing::ValuesIn(RecordCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(CalibrationYaml, HostileTest, ::testing::ValuesIn(CalibrationCases()),
                         CaseName);
INSTANTIATE_TEST_SUITE_P(SessionFolder, HostileTest, ::testing::ValuesIn(SessionCases()), CaseName);

}  // namespace
}  // namespace scanimate::hostile
