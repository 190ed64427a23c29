#pragma once
// The retarget benchmark's real workload (issue 12), generated through the
// libraries the way `scanimate sim` and `scanimate scan` make it, and cached
// in a folder so that reruns only load files:
//
//   CACHE/sessions/<clip>_<performer>_<triangles>_<fps>fps/
//       session/             a simulated session (one small camera: only its
//                            ground truth matters here): groundtruth/
//                            template_reference.obj, template_labels.json,
//                            template_poses.pc2, performer_rest.ply and, at
//                            25 fps, performer_poses.pc2
//       performer_bones.txt  the performer's triangle labels (TriangleBones)
//   CACHE/scans/<performer>_<triangles | mhN>/
//       scan.ply, scan_bones.txt   `scanimate scan`'s body and its labels
//
// Correspondences are suggested on load like `scanimate scan --template`
// does (SuggestLabelledCorrespondences), for any marker count.
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::retarget::bench {

// A simulated session: `clip` is "walk" (generated) or a CMU clip name in
// ../shared/data/mocap; `performer` as `scanimate sim --performer` takes it.
struct SessionSpec {
  std::string clip = "12_03_walk";
  std::string performer = "tall_slim";
  int triangles = 50000;  // generated performers
  double fps = 25;
  bool performer_meshes = true;  // ground truth per frame (--write-performer-meshes)
  std::string Name() const;      // the cache folder's name
};

// A body from `scanimate scan --performer P --triangles N` (or a MakeHuman
// recipe after `makehuman_subdivisions` Loop steps).
struct ScanSpec {
  std::string performer = "short_heavy";
  int triangles = 300000;
  int makehuman_subdivisions = 2;
  std::string Name() const;
};

// What a case reads from a cached session.
struct SimulatedTake {
  double fps = 0;
  Mesh template_reference;
  std::vector<int> template_labels;       // #F of template_reference
  std::vector<Vertices> template_poses;   // the posed template per frame
  Mesh performer_rest;                    // the performer's own rest body
  std::vector<int> performer_labels;      // #F of performer_rest
  std::vector<Vertices> performer_poses;  // ground truth per frame (may be empty)
};

struct LabelledScan {
  Mesh mesh;
  std::vector<int> labels;  // #F
};

// The session folder of `spec` under `cache`, simulated first when missing.
std::filesystem::path EnsureSession(const std::filesystem::path& cache, const SessionSpec& spec);
// Its first `max_frames` frames (all when <= 0).
SimulatedTake LoadTake(const std::filesystem::path& cache, const SessionSpec& spec, int max_frames);

// The scan of `spec` under `cache`, generated first when missing.
LabelledScan LoadScan(const std::filesystem::path& cache, const ScanSpec& spec);

// `markers` template triangles as `scanimate scan --markers-per-segment`
// picks them (TemplateMarkerTriangles, ceil(markers / 16) per segment),
// thinned evenly to exactly `markers`, each paired with the nearest target
// triangle of the same label.
Correspondences SuggestMarkers(const Mesh& template_reference,
                               const std::vector<int>& template_labels, const LabelledScan& target,
                               int markers);

}  // namespace scanimate::retarget::bench
