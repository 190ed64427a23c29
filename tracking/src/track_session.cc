#include "scanimate/tracking/track_session.h"

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include "scanimate/acquisition/silhouette.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/progress.h"
#include "scanimate/core/staging_folder.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/motion_clip.h"
#include "scanimate/tracking/pose_tables.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::tracking {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double CpuSeconds() {
  timespec now{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

std::string FormatNumber(double value) {
  if (std::isnan(value)) return "nan";
  char text[40];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, value);
  return std::string(text, ec == std::errc() ? end : text);
}

std::string Join(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

// A CSV field that may hold commas or quotes.
std::string QuoteField(const std::string& text) {
  std::string quoted = "\"";
  for (char c : text) {
    quoted += c;
    if (c == '"') quoted += '"';
  }
  return quoted + "\"";
}

void WriteTable(const fs::path& path, const std::vector<std::string>& columns,
                const std::vector<std::vector<double>>& rows) {
  std::ofstream out(path);
  for (std::size_t i = 0; i < columns.size(); ++i) out << (i ? "," : "") << columns[i];
  out << "\n";
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < row.size(); ++i) out << (i ? "," : "") << FormatNumber(row[i]);
    out << "\n";
  }
  out.close();
  if (!out) throw InputError(path.string() + ": cannot write");
}

void WriteReport(const fs::path& path, const Calibration& calibration,
                 const std::vector<FrameReport>& reports) {
  std::ofstream out(path);
  out << "frame_index,energy";
  for (const Camera& camera : calibration.cameras) out << ",iou_" << camera.name;
  out << ",views_used,left_out,iterations,ms,lost,recovered,late\n";
  for (const FrameReport& r : reports) {
    out << r.frame_index << "," << FormatNumber(r.energy);
    for (std::size_t c = 0; c < calibration.cameras.size(); ++c)
      out << "," << FormatNumber(c < r.iou.size() ? r.iou[c] : std::nan(""));
    std::string left_out;
    for (const std::string& why : r.left_out) left_out += (left_out.empty() ? "" : "; ") + why;
    out << "," << r.views_used << "," << QuoteField(left_out) << "," << r.iterations << ","
        << FormatNumber(r.milliseconds) << "," << r.lost << "," << r.recovered << "," << r.late
        << "\n";
  }
  out.close();
  if (!out) throw InputError(path.string() + ": cannot write");
}

}  // namespace

// ----------------------------------------------------------- the frames --

struct SessionFrames::Impl {
  SessionReader session;
  Calibration calibration;
  std::vector<int> session_camera;  // per chosen camera: its index in the session
  std::vector<std::int64_t> frame_indices;
  std::vector<acquisition::SilhouetteExtractor> extractors;  // when the session has no masks

  explicit Impl(const fs::path& folder) : session(folder) {}
};

SessionFrames::SessionFrames(const fs::path& folder, const std::vector<std::string>& cameras,
                             const std::string& cameras_option)
    : impl_(std::make_unique<Impl>(folder)) {
  Impl& impl = *impl_;
  const SessionInfo& info = impl.session.info();
  const fs::path calibration_file = impl.session.calibration_file();
  const Calibration full = ReadCalibration(calibration_file);
  if (full.cameras.size() != info.cameras.size()) {
    throw InputError(calibration_file.string() + ": " + std::to_string(full.cameras.size()) +
                     " camera(s), but the session has " + std::to_string(info.cameras.size()) +
                     " (" + Join(info.cameras) + ")");
  }
  std::vector<std::string> calibration_names;
  for (const Camera& camera : full.cameras) calibration_names.push_back(camera.name);
  for (const Camera& camera : full.cameras) {
    if (impl.session.CameraIndex(camera.name) < 0) {
      throw InputError(calibration_file.string() + ": camera '" + camera.name +
                       "' is not one of the session's cameras (" + Join(info.cameras) + ")");
    }
    if (camera.intrinsics.width != info.width || camera.intrinsics.height != info.height) {
      throw InputError(calibration_file.string() + ": camera '" + camera.name + "' is " +
                       std::to_string(camera.intrinsics.width) + "x" +
                       std::to_string(camera.intrinsics.height) + ", the session's frames are " +
                       std::to_string(info.width) + "x" + std::to_string(info.height));
    }
  }
  std::set<std::string> chosen(cameras.begin(), cameras.end());
  for (const std::string& name : cameras) {
    if (std::find(calibration_names.begin(), calibration_names.end(), name) ==
        calibration_names.end()) {
      throw InputError(cameras_option + ": '" + name + "' is not a camera of the session (" +
                       Join(calibration_names) + ")");
    }
  }
  if (!cameras.empty() && chosen.size() != cameras.size())
    throw InputError(cameras_option + ": a camera is named twice");
  for (const Camera& camera : full.cameras) {
    if (!chosen.empty() && chosen.count(camera.name) == 0) continue;
    impl.calibration.cameras.push_back(camera);
    impl.session_camera.push_back(impl.session.CameraIndex(camera.name));
  }

  std::int64_t first = std::numeric_limits<std::int64_t>::max();
  std::int64_t last = std::numeric_limits<std::int64_t>::min();
  for (int camera : impl.session_camera) {
    const auto& frames = impl.session.frames(camera);
    if (frames.empty()) continue;
    first = std::min(first, frames.front().frame_index);
    last = std::max(last, frames.back().frame_index);
  }
  for (std::int64_t k = first; first <= last && k <= last; ++k) impl.frame_indices.push_back(k);

  if (!info.has_masks) {
    acquisition::SilhouetteOptions options;  // the acquire daemon's defaults
    options.pixel_format = info.pixel_format;
    for (int camera : impl.session_camera)
      impl.extractors.emplace_back(impl.session.ReadBackground(camera), options);
  }
}

SessionFrames::~SessionFrames() = default;
SessionFrames::SessionFrames(SessionFrames&&) noexcept = default;
SessionFrames& SessionFrames::operator=(SessionFrames&&) noexcept = default;

const SessionReader& SessionFrames::session() const { return impl_->session; }
const Calibration& SessionFrames::calibration() const { return impl_->calibration; }
const std::vector<std::int64_t>& SessionFrames::frame_indices() const {
  return impl_->frame_indices;
}
bool SessionFrames::extracts_silhouettes() const { return !impl_->extractors.empty(); }

TrackingFrame SessionFrames::Frame(std::size_t k) {
  Impl& impl = *impl_;
  TrackingFrame frame;
  frame.frame_index = impl.frame_indices.at(k);
  for (std::size_t c = 0; c < impl.session_camera.size(); ++c) {
    const int camera = impl.session_camera[c];
    const std::int64_t listed = impl.session.FindFrame(camera, frame.frame_index);
    cv::Mat mask;
    if (listed >= 0) {
      const auto position = static_cast<std::size_t>(listed);
      if (impl.extractors.empty()) {
        mask = impl.session.ReadMask(camera, position);
      } else {
        // A frame too dark to judge gives an all-zero mask, which the
        // tracker leaves out as an empty view.
        impl.extractors[c].Extract(impl.session.ReadFrame(camera, position), &mask);
      }
    }
    frame.masks.push_back(std::move(mask));
  }
  return frame;
}

// ---------------------------------------------------------------- the job --

bool TrackSessionJob::IsValid(std::string* why) const {
  auto fail = [why](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (session.empty()) return fail("no session given");
  if (output_folder.empty()) return fail("no output folder given");
  if (shape_frames < 1 || shape_frames > 100000)
    return fail("shape_frames must be in 1..100000, not " + std::to_string(shape_frames));
  if (max_frames < 0) return fail("max_frames must not be negative");
  if (rest_pose && !rest_pose->allFinite()) return fail("rest_pose is not finite");
  return tracker.IsValid(why);
}

TrackSessionStopped::TrackSessionStopped()
    : std::runtime_error("stopped before the last frame; no output written") {}

JointErrorSummary CompareJoints(const GroundTruthTable& truth, const Skeleton& skeleton,
                                const std::vector<FrameReport>& reports) {
  std::map<std::int64_t, const std::vector<double>*> rows;
  for (const auto& row : truth.rows)
    if (!row.empty()) rows[static_cast<std::int64_t>(row[0])] = &row;
  JointErrorSummary summary;
  double sum = 0;
  for (const FrameReport& report : reports) {
    const auto it = rows.find(report.frame_index);
    if (it == rows.end()) continue;
    const std::vector<double>& row = *it->second;
    const auto joints = skeleton.JointPositions(report.pose);
    double frame_sum = 0;
    for (int j = 0; j < kNumBones; ++j) {
      const Eigen::Vector3d expected(row[1 + 3 * j], row[2 + 3 * j], row[3 + 3 * j]);
      const double error_mm = 1000.0 * (joints[j] - expected).norm();
      frame_sum += error_mm;
      summary.worst_joint_mm = std::max(summary.worst_joint_mm, error_mm);
    }
    const double frame_mean = frame_sum / kNumBones;
    sum += frame_mean;
    if (summary.frames == 0 || frame_mean > summary.worst_frame_mm) {
      summary.worst_frame_mm = frame_mean;
      summary.worst_frame = report.frame_index;
    }
    ++summary.frames;
  }
  if (summary.frames > 0) summary.mean_mm = sum / static_cast<double>(summary.frames);
  return summary;
}

TrackSessionResult RunTrackSession(const TrackSessionJob& job) {
  const auto start = Clock::now();
  std::string why;
  if (!job.IsValid(&why)) throw InputError("track: " + why);
  CheckOutputLocation(job.output_folder, "--out");
  std::vector<fs::path> existing;
  for (const char* name : kTrackOutputFiles) {
    std::error_code error;
    if (fs::exists(job.output_folder / name, error)) existing.push_back(job.output_folder / name);
  }
  if (!existing.empty() && !job.overwrite) {
    throw InputError(job.output_folder.string() + ": already holds output (" +
                     existing.front().filename().string() +
                     ", ...); pass --overwrite to replace it");
  }
  auto stop_requested = [&job] { return job.stop != nullptr && job.stop->load(); };

  SessionFrames frames(job.session, job.cameras);
  const SessionReader& session = frames.session();
  const std::vector<std::int64_t>& indices = frames.frame_indices();
  if (indices.empty())
    throw InputError(job.session.string() + ": no camera delivered a frame; nothing to track");
  const std::size_t num_frames =
      job.max_frames > 0 ? std::min<std::size_t>(indices.size(), job.max_frames) : indices.size();
  std::optional<GroundTruthTable> truth;
  if (session.has_ground_truth() && fs::exists(session.GroundTruthPath("joints.csv"))) {
    truth = session.ReadGroundTruthTable("joints");
    if (truth->columns != JointTableColumns()) {
      throw InputError(session.GroundTruthPath("joints.csv").string() +
                       ": the columns are not those of joints.csv (docs/sessions.md)");
    }
  }

  TrackSessionResult result;
  if (!job.shape_file.empty()) {
    result.shape = ReadPerformerShape(job.shape_file);
  } else {
    std::vector<TrackingFrame> first;
    for (std::size_t k = 0; k < std::min<std::size_t>(num_frames, job.shape_frames); ++k)
      first.push_back(frames.Frame(k));
    result.shape = FitPerformerShape(frames.calibration(), first);
    result.shape_fitted = true;
  }
  if (stop_requested()) throw TrackSessionStopped();

  Tracker tracker(frames.calibration(), result.shape, job.tracker);
  std::optional<Progress> progress;
  if (job.show_progress) progress.emplace("track", num_frames);
  double iou_sum = 0;
  std::int64_t iou_count = 0;
  for (std::size_t k = 0; k < num_frames; ++k) {
    if (stop_requested()) throw TrackSessionStopped();
    const TrackingFrame frame = frames.Frame(k);
    for (const cv::Mat& mask : frame.masks) {
      if (mask.empty()) {
        ++result.incomplete_frames;
        break;
      }
    }
    const auto wall = Clock::now();
    const double cpu = CpuSeconds();
    FrameReport report = tracker.Track(frame);
    result.tracking_cpu_seconds += CpuSeconds() - cpu;
    result.tracking_seconds += std::chrono::duration<double>(Clock::now() - wall).count();
    result.lost += report.lost;
    result.recovered += report.recovered;
    result.late += report.late;
    for (double iou : report.iou) {
      if (std::isnan(iou)) continue;
      result.min_iou = std::min(result.min_iou, iou);
      iou_sum += iou;
      ++iou_count;
    }
    result.reports.push_back(std::move(report));
    if (progress) progress->Advance();
  }
  if (progress) progress->Done();
  result.frames = static_cast<std::int64_t>(num_frames);
  result.mean_iou = iou_count > 0 ? iou_sum / static_cast<double>(iou_count) : 0.0;
  const TemplateBody& body = tracker.body();
  if (truth) result.joint_error = CompareJoints(*truth, body.skeleton(), result.reports);

  // Everything is tracked: write into the staging folder, then move into place.
  if (stop_requested()) throw TrackSessionStopped();
  CreatedFolder output_folder(job.output_folder);
  RemoveAbandonedStaging(job.output_folder);
  StagingFolder staging(job.output_folder);
  const fs::path& s = staging.path();
  std::vector<std::vector<double>> pose_rows, joint_rows;
  for (const FrameReport& r : result.reports) {
    pose_rows.push_back(PoseTableRow(r.frame_index, r.pose));
    joint_rows.push_back(JointTableRow(r.frame_index, body.skeleton(), r.pose));
  }
  WriteTable(s / "poses.csv", PoseTableColumns(), pose_rows);
  WriteTable(s / "joints.csv", JointTableColumns(), joint_rows);
  WriteReport(s / "report.csv", frames.calibration(), result.reports);
  WriteMesh(s / "template_reference.obj", body.ReferenceMesh(job.rest_pose.value_or(APose(45.0))),
            MeshFormat::kObj);
  WriteTemplateLabels(s / "template_labels.json", body);
  {
    Pc2Writer poses(s / "template_poses.pc2", body.num_vertices(),
                    static_cast<float>(result.reports.front().frame_index),
                    static_cast<float>(session.info().fps));
    for (const FrameReport& r : result.reports) poses.Append(body.Pose(r.pose));
    poses.Finish();
  }
  MotionClip clip;
  clip.fps = session.info().fps;
  clip.shape = body.skeleton().shape();
  for (const FrameReport& r : result.reports) clip.poses.push_back(r.pose);
  WriteBvh(s / "tracked.bvh", TemplateMotionToBvh(clip));
  WritePerformerShape(s / "shape.json", result.shape);

  output_folder.Keep();
  for (const fs::path& old : existing) fs::remove(old);
  for (const char* name : kTrackOutputFiles) {
    fs::rename(s / name, job.output_folder / name);
    result.outputs.push_back(job.output_folder / name);
  }
  result.total_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace scanimate::tracking
