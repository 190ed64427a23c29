#include "retarget_workload.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/progress.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/performer_spec.h"
#include "scanimate/sim/studio.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::retarget::bench {
namespace {

namespace fs = std::filesystem;

fs::path MakeHumanDir() { return fs::path(SCANIMATE_SHARED_DATA) / "makehuman"; }

fs::path MocapFile(const std::string& clip) {
  return fs::path(SCANIMATE_SHARED_DATA) / "mocap" / (clip + ".bvh");
}

std::string SafeName(std::string name) {
  std::replace(name.begin(), name.end(), ':', '-');
  return name;
}

// One label per line; the files are the cache's own.
void WriteLabels(const fs::path& path, const std::vector<int>& labels) {
  const fs::path partial = path.string() + ".partial";
  {
    std::ofstream out(partial);
    for (const int label : labels) out << label << '\n';
    if (!out) throw InputError(partial.string() + ": cannot write");
  }
  fs::rename(partial, path);
}

std::vector<int> ReadLabels(const fs::path& path, Eigen::Index expected) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open");
  std::vector<int> labels;
  labels.reserve(static_cast<std::size_t>(expected));
  for (int label = 0; in >> label;) labels.push_back(label);
  if (static_cast<Eigen::Index>(labels.size()) != expected) {
    throw InputError(path.string() + ": " + std::to_string(labels.size()) + " labels for " +
                     std::to_string(expected) + " triangles (delete the cache folder)");
  }
  return labels;
}

// The motion as `scanimate sim --motion` makes it for this performer.
tracking::MotionClip MakeMotion(const std::string& clip, const tracking::BodyShape& shape) {
  if (clip == "walk") {
    sim::WalkOptions walk;
    walk.duration_s = 6;  // 150 frames at 25 fps
    walk.shape = shape;
    return sim::GenerateWalk(walk);
  }
  const fs::path file = MocapFile(clip);
  if (!fs::exists(file)) throw InputError("clip '" + clip + "': no " + file.string());
  const tracking::BvhMotion bvh = tracking::ReadBvh(file);
  sim::BvhImportOptions import;
  import.shape = shape;
  import.performer_height_m = shape.Height();
  return sim::ImportBvh(bvh, sim::DetectBvhMapping(bvh), import);
}

sim::PerformerSpec Performer(const std::string& performer, int triangles, int subdivisions) {
  sim::PerformerSpec spec;
  spec.performer = performer;
  spec.triangles = triangles;
  spec.makehuman_dir = MakeHumanDir();
  spec.makehuman_subdivisions = subdivisions;
  return spec;
}

bool IsMakeHuman(const std::string& performer) { return performer.rfind("makehuman:", 0) == 0; }

}  // namespace

std::string SessionSpec::Name() const {
  return SafeName(clip + "_" + performer + "_" + std::to_string(triangles) + "_" +
                  std::to_string(static_cast<int>(std::lround(fps))) + "fps" +
                  (performer_meshes ? "_truth" : ""));
}

std::string ScanSpec::Name() const {
  return SafeName(performer + "_" +
                  (IsMakeHuman(performer) ? "mh" + std::to_string(makehuman_subdivisions)
                                          : std::to_string(triangles)));
}

fs::path EnsureSession(const fs::path& cache, const SessionSpec& spec) {
  const fs::path folder = cache / "sessions" / spec.Name();
  const fs::path session = folder / "session";
  if (fs::exists(session / "session.yaml") && fs::exists(folder / "performer_bones.txt"))
    return folder;
  std::fprintf(stderr, "simulating session %s (cached for later runs)\n", spec.Name().c_str());
  const sim::Person person = sim::MakePerformer(Performer(spec.performer, spec.triangles, 1));
  const tracking::MotionClip motion = MakeMotion(spec.clip, person.shape);
  // One small camera: the images are not what this benchmark reads, only the
  // ground truth the session writer adds beside them.
  sim::SimulationOptions options;
  options.rig.num_cameras = 1;
  options.rig.width = 64;
  options.rig.height = 48;
  options.rig.fps = spec.fps;
  options.write_template = true;
  options.write_performer_meshes = spec.performer_meshes;
  sim::StudioSimulation simulation(person, motion, options);
  fs::remove_all(folder);
  fs::create_directories(folder);
  const fs::path partial = folder / "session.partial";
  Progress progress("simulate " + spec.clip, static_cast<std::size_t>(simulation.num_frames()));
  sim::WriteSimulatedSession(simulation, partial, &progress);
  progress.Done();
  WriteLabels(folder / "performer_bones.txt", sim::TriangleBones(person));
  fs::rename(partial, session);
  return folder;
}

SimulatedTake LoadTake(const fs::path& cache, const SessionSpec& spec, int max_frames) {
  const fs::path folder = EnsureSession(cache, spec);
  const SessionReader session(folder / "session");
  SimulatedTake take;
  take.fps = spec.fps;
  take.template_reference = ReadMesh(session.GroundTruthPath("template_reference.obj"));
  take.template_labels =
      tracking::ReadTemplateLabels(session.GroundTruthPath("template_labels.json"));
  take.performer_rest = ReadMesh(session.GroundTruthPath("performer_rest.ply"));
  take.performer_labels = ReadLabels(folder / "performer_bones.txt", take.performer_rest.F.rows());
  auto first_frames = [&](std::vector<Vertices> frames) {
    if (max_frames > 0 && static_cast<int>(frames.size()) > max_frames) frames.resize(max_frames);
    return frames;
  };
  take.template_poses = first_frames(ReadPc2(session.GroundTruthPath("template_poses.pc2")).frames);
  if (spec.performer_meshes) {
    take.performer_poses =
        first_frames(ReadPc2(session.GroundTruthPath("performer_poses.pc2")).frames);
  }
  return take;
}

LabelledScan LoadScan(const fs::path& cache, const ScanSpec& spec) {
  const fs::path folder = cache / "scans" / spec.Name();
  const fs::path scan_file = folder / "scan.ply";
  const fs::path labels_file = folder / "scan_bones.txt";
  LabelledScan scan;
  if (!fs::exists(scan_file) || !fs::exists(labels_file)) {
    std::fprintf(stderr, "making scan %s (cached for later runs)\n", spec.Name().c_str());
    const sim::Person person =
        sim::MakePerformer(Performer(spec.performer, spec.triangles, spec.makehuman_subdivisions));
    fs::create_directories(folder);
    WriteMesh(scan_file, person.rest_mesh, MeshFormat::kPlyBinary);
    WriteLabels(labels_file, sim::TriangleBones(person));
  }
  scan.mesh = ReadMesh(scan_file);
  scan.labels = ReadLabels(labels_file, scan.mesh.F.rows());
  return scan;
}

Correspondences SuggestMarkers(const Mesh& template_reference,
                               const std::vector<int>& template_labels, const LabelledScan& target,
                               int markers) {
  const int per_segment = (markers + tracking::kNumBones - 1) / tracking::kNumBones;
  const std::vector<int> candidates =
      tracking::TemplateMarkerTriangles(template_labels, per_segment);
  std::vector<int> chosen;
  const std::size_t n = std::min<std::size_t>(markers, candidates.size());
  for (std::size_t i = 0; i < n; ++i) chosen.push_back(candidates[i * candidates.size() / n]);
  return SuggestLabelledCorrespondences(
      {&template_reference, &template_labels, "template_reference.obj", "template_labels.json"},
      {&target.mesh, &target.labels, "scan.ply", "scan_bones.txt"}, chosen, "(suggested)");
}

}  // namespace scanimate::retarget::bench
