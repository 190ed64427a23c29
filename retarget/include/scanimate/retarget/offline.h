#pragma once
// Offline retargeting of a recorded template motion (what `scanimate
// retarget` runs): load and validate the meshes and markers first, then
// deform frame by frame and write the result so that nothing half-written
// looks complete.
#include <atomic>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "scanimate/core/mesh.h"
#include "scanimate/retarget/retargeter.h"

namespace scanimate::retarget {

enum class FrameFormat { kObj, kPly, kPc2 };

// Parses "obj", "ply" or "pc2"; throws InputError otherwise.
FrameFormat ParseFrameFormat(const std::string& name);

// Posed template frames: a folder of .obj/.ply files (sorted by file name,
// each with the reference's connectivity) or a .pc2 file with the
// reference's point count. Folder frames are read one at a time by Frame();
// a PC2 (float32, compact) is read whole. Throws InputError naming the file.
class TemplatePoseSource {
 public:
  // Lists the frames; `reference` must outlive the source.
  TemplatePoseSource(const std::filesystem::path& path, const Mesh& reference);
  int size() const;
  // Frame k (#V by 3); valid until the next call.
  const Vertices& Frame(int k);

 private:
  const Mesh& reference_;
  std::vector<std::filesystem::path> files_;
  std::vector<Vertices> cached_frames_;
  Vertices current_;
};

// All frames at once (tests, small takes).
std::vector<Vertices> ReadTemplatePoses(const std::filesystem::path& path, const Mesh& reference);

struct OfflineRetargetJob {
  std::filesystem::path template_reference;
  std::filesystem::path template_poses;
  std::filesystem::path target;
  std::filesystem::path correspondences;
  std::filesystem::path output_folder;
  FrameFormat format = FrameFormat::kPly;
  RetargetOptions options;
  bool overwrite = false;     // replace earlier output in output_folder
  bool show_progress = true;  // progress on standard error
  // Checked before each frame (e.g. set by a SIGTERM handler): when true the
  // run stops, removes its staging folder and throws OfflineRetargetStopped.
  // Not owned; may be null.
  const std::atomic<bool>* stop = nullptr;
};

// Thrown by RunOfflineRetarget when job.stop was set.
class OfflineRetargetStopped : public std::runtime_error {
 public:
  OfflineRetargetStopped();
};

struct OfflineRetargetResult {
  int frames = 0;
  std::vector<std::filesystem::path> outputs;  // files written, in order
  RetargetSetupSummary setup;
  double median_frame_ms = 0;  // Deform alone
  double p95_frame_ms = 0;
  // Per phase, the median over frames of Retargeter::last_frame_timings()
  // (poisson_solves: the median count).
  RetargetFrameTimings median_phase_timings;
  double total_seconds = 0;
};

// Output: NNNNNN.obj / NNNNNN.ply per frame (six digits from 000000), or
// animation.pc2 plus the rest mesh rest.obj. Files are written into a hidden
// staging folder inside output_folder and moved into place only when every
// frame is done; on failure the staging folder is removed, and so is
// output_folder if this run created it. Staging folders of earlier runs whose
// process is gone (SIGKILL) are removed. Nothing is created before every
// input is read and checked. Without `overwrite`, existing output files in
// the folder are an error.
OfflineRetargetResult RunOfflineRetarget(const OfflineRetargetJob& job);

}  // namespace scanimate::retarget
