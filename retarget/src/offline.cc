#include "scanimate/retarget/offline.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <regex>

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/staging_folder.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::retarget {
namespace fs = std::filesystem;

namespace {

RetargetFrameTimings MedianPhaseTimings(const std::vector<RetargetFrameTimings>& frames) {
  RetargetFrameTimings median;
  if (frames.empty()) return median;
  auto median_of = [&frames](auto field) {
    std::vector<double> values;
    values.reserve(frames.size());
    for (const auto& f : frames) values.push_back(static_cast<double>(f.*field));
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  };
  median.rotations_ms = median_of(&RetargetFrameTimings::rotations_ms);
  median.harmonic_ms = median_of(&RetargetFrameTimings::harmonic_ms);
  median.assembly_ms = median_of(&RetargetFrameTimings::assembly_ms);
  median.poisson_ms = median_of(&RetargetFrameTimings::poisson_ms);
  median.output_ms = median_of(&RetargetFrameTimings::output_ms);
  median.poisson_solves = static_cast<int>(median_of(&RetargetFrameTimings::poisson_solves));
  return median;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsMeshFile(const fs::path& path) {
  const std::string extension = Lower(path.extension().string());
  return extension == ".obj" || extension == ".ply";
}

std::string FrameName(int frame, FrameFormat format) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.%s", frame, format == FrameFormat::kObj ? "obj" : "ply");
  return name;
}

// Files of an earlier run that this one would replace or leave looking current.
std::vector<fs::path> ExistingOutputs(const fs::path& folder) {
  static const std::regex frame_name(R"(\d{6}\.(obj|ply))");
  std::vector<fs::path> found;
  if (!fs::is_directory(folder)) return found;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, frame_name) || name == "animation.pc2" || name == "rest.obj")
      found.push_back(entry.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

}  // namespace

OfflineRetargetStopped::OfflineRetargetStopped()
    : std::runtime_error("stopped before the last frame; no output written") {}

FrameFormat ParseFrameFormat(const std::string& name) {
  const std::string lower = Lower(name);
  if (lower == "obj") return FrameFormat::kObj;
  if (lower == "ply") return FrameFormat::kPly;
  if (lower == "pc2") return FrameFormat::kPc2;
  throw InputError("unknown output format \"" + name + "\" (expected obj, ply or pc2)");
}

TemplatePoseSource::TemplatePoseSource(const fs::path& path, const Mesh& reference)
    : reference_(reference) {
  if (fs::is_directory(path)) {
    for (const auto& entry : fs::directory_iterator(path))
      if (entry.is_regular_file() && IsMeshFile(entry.path())) files_.push_back(entry.path());
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) throw InputError(path.string() + ": no .obj or .ply frames in the folder");
    return;
  }
  if (Lower(path.extension().string()) == ".pc2") {
    PointCache cache = ReadPc2(path);
    if (cache.num_points != reference.V.rows()) {
      throw InputError(path.string() + ": point cache has " + std::to_string(cache.num_points) +
                       " points, the template reference " + std::to_string(reference.V.rows()) +
                       " vertices");
    }
    if (cache.frames.empty()) throw InputError(path.string() + ": point cache has no frames");
    cached_frames_ = std::move(cache.frames);
    return;
  }
  if (!fs::exists(path)) throw InputError(path.string() + ": no such file or folder");
  throw InputError(path.string() + ": template poses must be a folder of OBJ/PLY frames or a .pc2");
}

int TemplatePoseSource::size() const {
  return static_cast<int>(files_.empty() ? cached_frames_.size() : files_.size());
}

const Vertices& TemplatePoseSource::Frame(int k) {
  if (files_.empty()) return cached_frames_.at(k);
  const fs::path& file = files_.at(k);
  Mesh frame = ReadMesh(file);
  if (frame.V.rows() != reference_.V.rows() || frame.F.rows() != reference_.F.rows() ||
      frame.F != reference_.F) {
    throw InputError(file.string() + ": connectivity differs from the template reference (" +
                     std::to_string(frame.V.rows()) + " vertices, " +
                     std::to_string(frame.F.rows()) + " triangles; expected " +
                     std::to_string(reference_.V.rows()) + " and " +
                     std::to_string(reference_.F.rows()) + " with the same faces)");
  }
  current_ = std::move(frame.V);
  return current_;
}

std::vector<Vertices> ReadTemplatePoses(const fs::path& path, const Mesh& reference) {
  TemplatePoseSource source(path, reference);
  std::vector<Vertices> frames;
  frames.reserve(static_cast<std::size_t>(source.size()));
  for (int k = 0; k < source.size(); ++k) frames.push_back(source.Frame(k));
  return frames;
}

OfflineRetargetResult RunOfflineRetarget(const OfflineRetargetJob& job) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  // Everything is read and checked before anything is written.
  CheckOutputLocation(job.output_folder, "output folder");
  const Mesh reference = ReadMesh(job.template_reference);
  const Mesh target = ReadMesh(job.target);
  for (const auto& [mesh, file] :
       {std::pair{&reference, &job.template_reference}, std::pair{&target, &job.target}}) {
    if (mesh->F.rows() == 0) throw InputError(file->string() + ": no triangles");
  }
  const Correspondences correspondences = ReadCorrespondences(job.correspondences);
  // Frames from a folder are read (and checked) one at a time as they are
  // needed: a long take need not fit in memory.
  TemplatePoseSource poses(job.template_poses, reference);
  const int num_frames = poses.size();

  const auto existing = ExistingOutputs(job.output_folder);
  if (!existing.empty() && !job.overwrite) {
    throw InputError(job.output_folder.string() + ": already holds output (" +
                     existing.front().filename().string() +
                     ", ...); pass --overwrite to replace it");
  }
  auto stop_requested = [&job] { return job.stop != nullptr && job.stop->load(); };

  Retargeter retargeter(target, reference, correspondences, job.options);
  OfflineRetargetResult result;
  result.setup = retargeter.setup_summary();
  if (stop_requested()) throw OfflineRetargetStopped();
  // Validated: now create (last), clearing what killed runs left behind.
  CreatedFolder output_folder(job.output_folder);
  RemoveAbandonedStaging(job.output_folder);
  StagingFolder staging(job.output_folder);
  std::vector<std::string> names;
  std::optional<Pc2Writer> cache;
  if (job.format == FrameFormat::kPc2) {
    WriteMesh(staging.path() / "rest.obj", target, MeshFormat::kObj);
    names.push_back("rest.obj");
    cache.emplace(staging.path() / "animation.pc2", static_cast<int>(target.V.rows()));
  }

  std::optional<Progress> progress;
  if (job.show_progress) progress.emplace("retarget", num_frames);
  std::vector<double> frame_ms;
  std::vector<RetargetFrameTimings> phase_timings;
  Vertices deformed;
  Mesh output{Vertices(), target.F};
  for (int frame = 0; frame < num_frames; ++frame) {
    if (stop_requested()) throw OfflineRetargetStopped();
    const Vertices& posed = poses.Frame(frame);
    const auto frame_start = Clock::now();
    retargeter.Deform(posed, &deformed);
    frame_ms.push_back(
        std::chrono::duration<double, std::milli>(Clock::now() - frame_start).count());
    phase_timings.push_back(retargeter.last_frame_timings());
    if (cache) {
      cache->Append(deformed);
    } else {
      output.V = deformed;
      names.push_back(FrameName(frame, job.format));
      WriteMesh(staging.path() / names.back(), output,
                job.format == FrameFormat::kObj ? MeshFormat::kObj : MeshFormat::kPlyBinary);
    }
    if (progress) progress->Advance();
  }
  if (progress) progress->Done();
  if (cache) {
    cache->Finish();
    names.push_back("animation.pc2");
  }

  // Every frame is complete: replace the earlier output, then move into place.
  if (stop_requested()) throw OfflineRetargetStopped();
  output_folder.Keep();
  for (const auto& old : existing) fs::remove(old);
  for (const auto& name : names) {
    fs::rename(staging.path() / name, job.output_folder / name);
    result.outputs.push_back(job.output_folder / name);
  }
  result.frames = num_frames;
  std::vector<double> sorted = frame_ms;
  std::sort(sorted.begin(), sorted.end());
  result.median_frame_ms = sorted[sorted.size() / 2];
  result.p95_frame_ms = sorted[std::min(sorted.size() - 1, (sorted.size() * 95) / 100)];
  result.median_phase_timings = MedianPhaseTimings(phase_timings);
  result.total_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace scanimate::retarget
