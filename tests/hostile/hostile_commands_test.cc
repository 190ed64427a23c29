// Hostile inputs of the offline commands: the program itself, retarget, scan,
// sim, example and calibrate. One table per command (hostile.h).
#include <csignal>
#include <cstdint>
#include <cstring>

#include "hostile.h"
#include "scanimate/core/mesh_io.h"

namespace scanimate::hostile {
namespace {

using Options = std::vector<std::pair<std::string, std::string>>;

// The bad number every numeric option must refuse, by name.
const std::pair<const char*, const char*> kBadNumbers[] = {
    {"Nan", "nan"}, {"Inf", "inf"}, {"Overflow", "1e400"}, {"Garbage", "12abc"}};

std::string LongPath(std::size_t length) { return std::string(length, 'a'); }

// Output locations no command may accept, each refused before any work.
const std::pair<const char*, const char*> kBadOutputs[] = {
    {"OutInProc", "/proc/x"}, {"OutEmpty", ""}, {"OutUnderAFile", "afile/out"}};

// A PC2 header (docs/formats.md) with the given counts, then `floats` zeros.
std::string Pc2(std::int32_t points, std::int32_t samples, std::size_t floats = 0) {
  std::string bytes("POINTCACHE2\0", 12);
  const auto put = [&](auto value) {
    char raw[4];
    std::memcpy(raw, &value, 4);
    bytes.append(raw, 4);
  };
  put(std::int32_t{1});
  put(points);
  put(0.0f);
  put(1.0f);
  put(samples);
  bytes.append(floats * 4, '\0');
  return bytes;
}

int TemplatePoints(const Places& places) {
  return static_cast<int>(ReadMesh(places.inputs / "example/template_reference.obj").V.rows());
}

// ---------------------------------------------------------------- the program

std::vector<Case> ProgramCases() {
  std::vector<Case> cases;
  cases.push_back(MakeCase("NoSubcommand", {}, {}, {"subcommand"}));
  cases.push_back(MakeCase("UnknownSubcommand", {"retarg"}, {}, {"retarg"}));
  cases.back().forbidden = {"A subcommand is required"};
  cases.push_back(MakeCase("UnknownOption", {"--bogus"}, {}, {"--bogus"}));
  cases.push_back(MakeCase("UnknownSubcommandOption", {"example", "--out", "out", "--frams", "2"},
                           {}, {"--frams"}));
  return cases;
}

// ---------------------------------------------------------------- retarget

const std::vector<std::string> kRetarget = {"retarget",
                                            "--quiet",
                                            "--template-ref",
                                            "{in}/example/template_reference.obj",
                                            "--template-poses",
                                            "{in}/example/template_poses.pc2",
                                            "--target",
                                            "{in}/example/target.ply",
                                            "--correspondences",
                                            "{in}/example/correspondences.json",
                                            "--out",
                                            "out"};

std::vector<Case> RetargetCases() {
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    cases.push_back(
        MakeCase(std::move(name), With(kRetarget, with), std::move(files), std::move(message)));
    return cases.back();
  };
  // Missing, folders, empty, garbage: for every input file.
  for (const auto& [option, name] :
       std::vector<std::pair<std::string, std::string>>{{"--template-ref", "TemplateRef"},
                                                        {"--template-poses", "TemplatePoses"},
                                                        {"--target", "Target"},
                                                        {"--correspondences", "Correspondences"}}) {
    add(name + "Missing", {{option, "missing.file"}}, {"missing.file"});
    add(name + "IsAFolder", {{option, "folder.ply"}}, {"folder.ply"}, {{"folder.ply/", ""}});
    add(name + "Empty", {{option, "empty.ply"}}, {"empty.ply"}, {{"empty.ply", ""}});
    add(name + "Garbage", {{option, "garbage.ply"}}, {"garbage.ply"},
        {{"garbage.ply", std::string("\x89PNG\r\n\x1a\n\0\0\xff\xfe garbage\n", 20)}});
  }
  // Meshes.
  add("TargetTruncated", {{"--target", "cut.ply"}}, {"cut.ply"}).prepare = [](const Places& p) {
    const std::string ply = Text(p.inputs / "example/target.ply");
    Write(p.work / "cut.ply", ply.substr(0, ply.size() / 2));
  };
  add("TargetNoTriangles", {{"--target", "points.obj"}}, {"points.obj", "no triangles"},
      {{"points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"}});
  add("TargetPlyNoVertices", {{"--target", "none.ply"}}, {"none.ply"},
      {{"none.ply",
        "ply\nformat ascii 1.0\nelement vertex 0\nelement face 0\n"
        "property list uchar int vertex_indices\nend_header\n"}});
  add("TargetObjIndexNegativeHuge", {{"--target", "index.obj"}}, {"index.obj", "-99999"},
      {{"index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -99999\n"}});
  add("TargetObjNan", {{"--target", "nan.obj"}}, {"nan.obj"},
      {{"nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"}});
  add("TargetPlyHugeCount", {{"--target", "huge.ply"}}, {"huge.ply"},
      {{"huge.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
        "property float x\nproperty float y\nproperty float z\nelement face "
        "4000000000\nproperty list uchar int vertex_indices\nend_header\n"}});
  // A triangle soup: every triangle its own component. The error lists a few
  // and says what is likely wrong.
  add("TargetTriangleSoup", {{"--target", "soup.ply"}}, {"and", "more", "unwelded"}).prepare =
      [](const Places& p) {
        const Mesh target = ReadMesh(p.inputs / "example/target.ply");
        Mesh soup;
        soup.V.resize(target.F.rows() * 3, 3);
        soup.F.resize(target.F.rows(), 3);
        for (Eigen::Index f = 0; f < target.F.rows(); ++f) {
          for (int k = 0; k < 3; ++k) {
            soup.V.row(3 * f + k) = target.V.row(target.F(f, k));
            soup.F(f, k) = static_cast<int>(3 * f + k);
          }
        }
        WriteMesh(p.work / "soup.ply", soup, MeshFormat::kPlyBinary);
      };
  // Point caches: counts whose byte size overflows, huge, negative, short.
  add("PosesSizeWrapsPast64Bits", {{"--template-poses", "wrap.pc2"}}, {"wrap.pc2"},
      {{"wrap.pc2", Pc2(0x7fffffff, 0x7fffffff)}});
  add("PosesHugeHeader", {{"--template-poses", "huge.pc2"}}, {"huge.pc2"}).prepare =
      [](const Places& p) { Write(p.work / "huge.pc2", Pc2(TemplatePoints(p), 1000000000)); };
  add("PosesNegativeCount", {{"--template-poses", "negative.pc2"}}, {"negative.pc2"},
      {{"negative.pc2", Pc2(-1, 1)}});
  add("PosesTruncated", {{"--template-poses", "short.pc2"}}, {"short.pc2"}).prepare =
      [](const Places& p) { Write(p.work / "short.pc2", Pc2(TemplatePoints(p), 2, 5)); };
  add("PosesWrongPointCount", {{"--template-poses", "other.pc2"}}, {"other.pc2"},
      {{"other.pc2", Pc2(3, 1, 9)}});
  add("PosesNan", {{"--template-poses", "nan.pc2"}}, {"nan.pc2"}).prepare = [](const Places& p) {
    std::string bytes = Pc2(TemplatePoints(p), 1, 3 * TemplatePoints(p));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(bytes.data() + 32, &nan, 4);
    Write(p.work / "nan.pc2", bytes);
  };
  // Correspondences.
  const auto json = [](const std::string& pairs) {
    return "{\"version\": 1, \"pairs\": [" + pairs + "]}";
  };
  add("CorrespondencesTruncated", {{"--correspondences", "cut.json"}}, {"cut.json"},
      {{"cut.json", "{\"version\": 1, \"pairs\": [{\"template\": 1, \"tar"}});
  add("CorrespondencesWrongVersion", {{"--correspondences", "v3.json"}}, {"v3.json", "version"},
      {{"v3.json", "{\"version\": 3, \"pairs\": []}"}});
  // Version 2: fixed components (a pedestal kept at rest).
  add("CorrespondencesFixedOutOfRange", {{"--correspondences", "fixed.json"}},
      {"fixed.json", "fixed_components[0] (\"pedestal\")", "99999999", "out of range"},
      {{"fixed.json",
        "{\"version\": 2, \"pairs\": [{\"template\": 0, \"target\": 0}], "
        "\"fixed_components\": [{\"triangle\": 99999999, \"name\": \"pedestal\"}]}"}});
  add("CorrespondencesFixedInVersion1", {{"--correspondences", "fixed1.json"}},
      {"fixed1.json", "\"fixed_components\" needs \"version\": 2"},
      {{"fixed1.json", "{\"version\": 1, \"pairs\": [], \"fixed_components\": []}"}});
  add("CorrespondencesNoPairs", {{"--correspondences", "none.json"}}, {"none.json"},
      {{"none.json", json("")}});
  add("CorrespondencesIndexOverflow", {{"--correspondences", "big.json"}}, {"big.json"},
      {{"big.json", json("{\"template\": 1e400, \"target\": 0}")}});
  add("CorrespondencesIndexOutOfRange", {{"--correspondences", "range.json"}},
      {"range.json", "99999999"},
      {{"range.json", json("{\"template\": 0, \"target\": 99999999}")}});
  add("CorrespondencesLoadErrorNamesThePair", {{"--correspondences", "named.json"}},
      {"named.json", "left_knee"},
      {{"named.json", json("{\"template\": -1, \"target\": 0, \"name\": \"left_knee\"}")}});
  add("CorrespondencesTemplateUsedTwice", {{"--correspondences", "twice.json"}}, {"twice.json"},
      {{"twice.json", json("{\"template\": 0, \"target\": 0}, {\"template\": 0, \"target\": 1}")}});
  // Many problems: about ten are listed, then "and N more", in a short line.
  {
    std::string many;
    for (int k = 0; k < 20000; ++k) {
      many += (k ? ", " : "") + std::string("{\"template\": ") + std::to_string(1000000 + k) +
              ", \"target\": " + std::to_string(1000000 + k) + "}";
    }
    add("CorrespondencesManyProblems", {{"--correspondences", "many.json"}},
        {"many.json", "and", "more"}, {{"many.json", json(many)}});
  }
  // Options.
  add("ThreadsHuge", {{"--threads", "100000"}}, {"--threads"}).timeout_s = 20;
  add("ThreadsNegative", {{"--threads", "-1"}}, {"--threads"});
  for (const auto& [name, value] : kBadNumbers)
    add(std::string("BodyScale") + name, {{"--body-scale", value}}, {"--body-scale"});
  add("ThreadsNan", {{"--threads", "nan"}}, {"--threads"});
  add("BodyScaleNegative", {{"--body-scale", "-1"}}, {"--body-scale"});
  add("MethodUnknown", {{"--method", "fastest"}}, {"--method", "fastest"});
  for (const auto& [name, value] : kBadNumbers)
    add(std::string("ConstraintWeight") + name, {{"--constraint-weight", value}},
        {"--constraint-weight"});
  add("ConstraintWeightNegative", {{"--constraint-weight", "-1"}}, {"--constraint-weight"});
  add("ConstraintWeightZero", {{"--constraint-weight", "0"}}, {"constraint_weight", "positive"});
  add("ConstraintsUnknown", {{"--constraints", "joints"}}, {"--constraints", "joints"});
  add("OrderingUnknown", {{"--ordering", "random"}}, {"--ordering", "random"});
  add("TranslationUnknown", {{"--translation", "teleport"}}, {"--translation", "teleport"});
  add("FormatUnknown", {{"--format", "fbx"}}, {"fbx"});
  for (const auto& [name, out] : kBadOutputs)
    add(name, {{"--out", out}}, {"--out"}, {{"afile", "x"}});
  add("OutPathTooLong", {{"--out", LongPath(5000)}}, {"--out"});
  add("OutNamePartTooLong", {{"--out", "out/" + LongPath(300)}}, {"--out"});
  add("OutIsAFile", {{"--out", "afile"}}, {"afile"}, {{"afile", "x"}});
  // A failed run leaves no --out folder (checked for every row); here a
  // failure found only after the meshes are read.
  add("FailedLateLeavesNoOutFolder", {{"--correspondences", "range.json"}}, {"range.json"},
      {{"range.json", json("{\"template\": 0, \"target\": 99999999}")}});
  // A staging folder whose process is gone is removed by the next run.
  Case& stale = add("RemovesStaleStaging", {}, {},
                    {{"out/.scanimate-partial-99999999/000000.obj", "left by a killed run"}});
  stale.exit_code = 0;
  stale.may_create = {"out"};
  stale.must_vanish = {"out/.scanimate-partial-99999999"};
  // SIGTERM and SIGINT mid-run remove the staging folder. The poses repeat
  // the example's frames, enough that the run is still going when its
  // staging folder appears.
  for (const auto& [name, signal] :
       {std::pair{"SigtermRemovesStaging", SIGTERM}, std::pair{"SigintRemovesStaging", SIGINT}}) {
    Case& c = add(name, {{"--template-poses", "long.pc2"}}, {});
    c.prepare = [](const Places& p) {
      const std::string two = Text(p.inputs / "example/template_poses.pc2");
      const std::string frames = two.substr(32);
      std::string bytes = Pc2(TemplatePoints(p), 400);
      for (int k = 0; k < 200; ++k) bytes += frames;
      Write(p.work / "long.pc2", bytes);
    };
    c.signal = signal;
    c.signal_in = "out";
    c.signal_when = ".scanimate-partial-";
    c.timeout_s = 60;
  }
  return cases;
}

// ---------------------------------------------------------------- scan

std::vector<Case> ScanCases() {
  const std::vector<std::string> scan = {"scan", "--out", "out"};
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    cases.push_back(
        MakeCase(std::move(name), With(scan, with), std::move(files), std::move(message)));
    return cases.back();
  };
  // Validate first, create last: no scan.ply when the template is unusable.
  add("TemplateWithoutGroundTruth", {{"--template", "nogt"}}, {"nogt"}).prepare =
      [](const Places& p) {
        fs::copy(p.inputs / "session", p.work / "nogt", fs::copy_options::recursive);
        fs::remove_all(p.work / "nogt/groundtruth");
      };
  add("TemplateMissing", {{"--template", "missing"}}, {"missing"});
  add("TemplateIsAFile", {{"--template", "afile"}}, {"afile"}, {{"afile", "x"}});
  add("TemplateEmptyFolder", {{"--template", "empty"}}, {"empty", "session.yaml"},
      {{"empty/", ""}});
  add("MarkersPerSegmentZero", {{"--markers-per-segment", "0"}}, {"--markers-per-segment"});
  add("MarkersPerSegmentNegative", {{"--markers-per-segment", "-5"}}, {"--markers-per-segment"});
  for (const auto& [name, value] : kBadNumbers) {
    add(std::string("MarkersPerSegment") + name, {{"--markers-per-segment", value}},
        {"--markers-per-segment"});
  }
  add("TrianglesHuge", {{"--triangles", "2000000000"}}, {"--triangles"});
  add("TrianglesNegative", {{"--triangles", "-1"}}, {"--triangles"});
  add("TrianglesNan", {{"--triangles", "nan"}}, {"--triangles"});
  add("PerformerUnknown", {{"--performer", "giant"}}, {"--performer", "giant", "tall_slim"});
  add("PerformerRecipeUnknown", {{"--performer", "makehuman:giant"}},
      {"--performer", "giant", "heavy_male"});
  add("RestPoseUnknown", {{"--rest-pose", "handstand"}}, {"--rest-pose", "handstand"});
  add("PerformerSeedGarbage", {{"--performer-seed", "x"}}, {"--performer-seed"});
  for (const auto& [name, out] : kBadOutputs)
    add(name, {{"--out", out}}, {"--out"}, {{"afile", "x"}});
  add("OutPathTooLong", {{"--out", LongPath(5000)}}, {"--out"});
  add("OutNamePartTooLong", {{"--out", LongPath(300)}}, {"--out"});
  return cases;
}

// ---------------------------------------------------------------- sim

std::vector<Case> SimCases() {
  // Small, so a row whose bad value is wrongly accepted still ends soon.
  const std::vector<std::string> sim = {
      "sim", "--out",      "out", "--cameras", "2", "--width",     "32",    "--height",
      "24",  "--duration", "1",   "--frames",  "1", "--triangles", "20000", "--quiet"};
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    cases.push_back(
        MakeCase(std::move(name), With(sim, with), std::move(files), std::move(message)));
    return cases.back();
  };
  add("FramesNegative", {{"--frames", "-1"}}, {"--frames"});
  add("FramesHuge", {{"--frames", "1000000000000"}}, {"--frames"});
  add("CamerasZero", {{"--cameras", "0"}}, {"--cameras"});
  add("CamerasHuge", {{"--cameras", "100000"}}, {"--cameras"});
  add("WidthZero", {{"--width", "0"}}, {"--width"});
  add("WidthHuge", {{"--width", "1000000000"}}, {"--width"});
  add("HeightNegative", {{"--height", "-24"}}, {"--height"});
  // Every kind of bad number for one option, one kind each for the others.
  for (const auto& [name, value] : kBadNumbers)
    add(std::string("Fps") + name, {{"--fps", value}}, {"--fps"});
  add("DurationNan", {{"--duration", "nan"}}, {"--duration"});
  add("FovOverflow", {{"--fov", "1e400"}}, {"--fov"});
  add("NoiseInf", {{"--noise", "inf"}}, {"--noise"});
  add("RadiusGarbage", {{"--radius", "1m"}}, {"--radius"});
  add("K1Nan", {{"--k1", "nan"}}, {"--k1"});
  add("DurationNegative", {{"--duration", "-1"}}, {"--duration"});
  add("DurationHuge", {{"--duration", "1e300"}}, {"--duration"});
  add("DropRateAboveOne", {{"--drop-rate", "2"}}, {"--drop-rate"});
  add("JitterNan", {{"--jitter-ms", "nan"}}, {"--jitter-ms"});
  add("ClockDriftInf", {{"--clock-drift-ppm", "inf"}}, {"--clock-drift-ppm"});
  add("FlickerTooLarge", {{"--flicker", "5"}}, {"--flicker"});
  add("DarkGarbage", {{"--dark", "x:y"}}, {"--dark"});
  add("DarkCameraOutOfRange", {{"--dark", "99:0"}}, {"--dark"});
  add("DarkFrameOverflow", {{"--dark", "0:99999999999999999999"}}, {"--dark"});
  add("DisconnectEmptyRange", {{"--disconnect", "0:5:3"}}, {"--disconnect"});
  add("LightingChangeGarbage", {{"--lighting-change", "soon"}}, {"--lighting-change"});
  add("CalibrationBoardUnknown", {{"--calibration-board", "chessboard3d"}},
      {"--calibration-board", "chessboard3d"});
  add("MotionMissing", {{"--motion", "missing.bvh"}}, {"missing.bvh"});
  add("MotionEmpty", {{"--motion", "empty.bvh"}}, {"empty.bvh"}, {{"empty.bvh", ""}});
  add("MotionGarbage", {{"--motion", "garbage.bvh"}}, {"garbage.bvh"},
      {{"garbage.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET nan 0\n"}});
  add("MotionTruncated", {{"--motion", "cut.bvh"}}, {"cut.bvh"},
      {{"cut.bvh",
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition "
        "Zposition Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 1000000000\n"
        "Frame Time: 0.04\n0 0 0 0 0 0\n"}});
  add("BvhMappingMissing", {{"--bvh-mapping", "missing.json"}}, {"missing.json"});
  add("PerformerUnknown", {{"--performer", "giant"}}, {"--performer", "giant", "tall_slim"});
  add("PerformerRecipeUnknown", {{"--performer", "makehuman:giant"}},
      {"--performer", "giant", "heavy_male"});
  for (const auto& [name, out] : kBadOutputs)
    add(name, {{"--out", out}}, {"--out"}, {{"afile", "x"}});
  add("OutPathTooLong", {{"--out", LongPath(5000)}}, {"--out"});
  return cases;
}

// ---------------------------------------------------------------- example

std::vector<Case> ExampleCases() {
  const std::vector<std::string> example = {
      "example", "--out", "out", "--frames", "2", "--target-triangles", "2000"};
  std::vector<Case> cases;
  const auto add = [&](std::string name, Options with, std::vector<std::string> message,
                       std::vector<File> files = {}) -> Case& {
    cases.push_back(
        MakeCase(std::move(name), With(example, with), std::move(files), std::move(message)));
    return cases.back();
  };
  add("FramesNegative", {{"--frames", "-1"}}, {"--frames"});
  add("FramesZero", {{"--frames", "0"}}, {"--frames"});
  add("FramesHuge", {{"--frames", "1000000000000"}}, {"--frames"});
  add("FramesNan", {{"--frames", "nan"}}, {"--frames"});
  add("SegmentsZero", {{"--segments", "0"}}, {"--segments"});
  add("SegmentsHuge", {{"--segments", "100000000"}}, {"--segments"});
  add("TargetTrianglesNegative", {{"--target-triangles", "-1"}}, {"--target-triangles"});
  add("TargetTrianglesHuge", {{"--target-triangles", "4000000000"}}, {"--target-triangles"});
  add("SeedGarbage", {{"--seed", "abc"}}, {"--seed"});
  for (const auto& [name, out] : kBadOutputs)
    add(name, {{"--out", out}}, {"--out"}, {{"afile", "x"}});
  add("OutPathTooLong", {{"--out", LongPath(5000)}}, {"--out"});
  add("OutNamePartTooLong", {{"--out", LongPath(300)}}, {"--out"});
  return cases;
}

// ---------------------------------------------------------------- calibrate

std::vector<Case> CalibrateCases() {
  const std::vector<std::string> board = {"--checkerboard", "4x7", "--square-mm", "60"};
  auto command = [&](std::vector<std::string> args) {
    args.insert(args.end(), board.begin(), board.end());
    return args;
  };
  std::vector<Case> cases;
  cases.push_back(MakeCase("IntrinsicsNotAnImage",
                           command({"calibrate", "intrinsics", "view.png", "--out", "out.yaml"}),
                           {{"view.png", "not an image"}}, {"view.png", "not a PNG or JPEG"}));
  cases.push_back(MakeCase("IntrinsicsNoImages",
                           command({"calibrate", "intrinsics", "empty", "--out", "out.yaml"}),
                           {{"empty/", ""}}, {"empty", "holds no images"}));
  cases.push_back(MakeCase("IntrinsicsNoBoard",
                           {"calibrate", "intrinsics", "{in}/plate.png", "--out", "out.yaml"}, {},
                           {"give --checkerboard, --charuco or --board-json"}));
  cases.push_back(MakeCase("IntrinsicsBoardNotColsByRows",
                           {"calibrate", "intrinsics", "{in}/plate.png", "--out", "out.yaml",
                            "--checkerboard", "4y7", "--square-mm", "60"},
                           {}, {"--checkerboard", "4y7", "COLSxROWS"}));
  cases.push_back(
      MakeCase("IntrinsicsBoardNotSeen",
               command({"calibrate", "intrinsics", "{in}/plate.png", "--out", "out.yaml"}), {},
               {"cam0", "board not found"}));
  cases.push_back(MakeCase("RigNotASession", command({"calibrate", "rig", "afile", "--quiet"}),
                           {{"afile", "x"}}, {"afile"}));
  cases.push_back(MakeCase("CheckNothingChecked",
                           command({"calibrate", "check", "{in}/session", "--quiet"}), {},
                           {"session", "nothing was checked"}));
  cases.push_back(MakeCase(
      "CheckCalibrationMissing",
      command({"calibrate", "check", "{in}/session", "--calibration", "missing.yaml", "--quiet"}),
      {}, {"missing.yaml", "no calibration to check"}));
  for (const auto& [name, value] : kBadNumbers) {
    cases.push_back(MakeCase(std::string("CheckMovedPx") + name,
                             command({"calibrate", "check", "{in}/session", "--moved-px", value}),
                             {}, {"--moved-px"}));
  }
  cases.push_back(MakeCase(
      "LiveBadEndpoint",
      command({"calibrate", "live", "--connect", "tcp://127.0.0.1:99999", "--seconds", "1"}), {},
      {"--connect", "99999"}));
  cases.push_back(MakeCase("LiveNoEndpoint", command({"calibrate", "live", "--seconds", "1"}), {},
                           {"--connect"}));
  cases.push_back(MakeCase(
      "LiveIntervalZero",
      command({"calibrate", "live", "--connect", "tcp://127.0.0.1:5999", "--interval", "0"}), {},
      {"--interval"}));
  cases.push_back(MakeCase("LiveCalibrationMissing",
                           command({"calibrate", "live", "--connect", "tcp://127.0.0.1:5999",
                                    "--calibration", "missing.yaml", "--seconds", "1"}),
                           {}, {"missing.yaml"}));
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Program, HostileTest, ::testing::ValuesIn(ProgramCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Retarget, HostileTest, ::testing::ValuesIn(RetargetCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Scan, HostileTest, ::testing::ValuesIn(ScanCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Sim, HostileTest, ::testing::ValuesIn(SimCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Example, HostileTest, ::testing::ValuesIn(ExampleCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Calibrate, HostileTest, ::testing::ValuesIn(CalibrateCases()), CaseName);

}  // namespace
}  // namespace scanimate::hostile
