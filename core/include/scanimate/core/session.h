#pragma once
// Recorded sessions: what the recorder and the simulator write and every
// offline tool and the replay camera backend read (DESIGN.md "Files a user
// touches"; the layout is documented in docs/sessions.md).
//
//   SESSION/session.yaml                      rig, fps, cameras, start time
//   SESSION/calibration.yaml                  OpenCV FileStorage YAML (core/camera.h)
//   SESSION/<camera>/timestamps.csv           one line per completed frame: its
//                                             stamps and where its record is
//   SESSION/<camera>/frames-000000.zst        chunk files: each frame (and its
//                                             silhouette) coded losslessly
//   SESSION/background/<camera>.png           plates of the empty studio
//   SESSION/groundtruth/...                   synthetic sessions only
//
// That is format 2; format 1 (a PNG per frame under <camera>/frames/ and
// masks/) still reads, and is written when SessionInfo::format_version is 1.
//
// Crash safety: a frame's record is appended to its chunk with one write
// before its line is appended to timestamps.csv with another, so every
// frame listed there is complete even after SIGKILL.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace scanimate {

inline constexpr int kSessionFormatVersion = 2;  // the newest; 1 still reads

enum class PixelFormat {
  kBgr8,        // 3 x 8 bit, OpenCV's channel order
  kMono8,       // 8 bit grey
  kBayerBggr8,  // 8 bit raw Bayer mosaic, BGGR (OpenCV's COLOR_BayerRG2BGR reads it)
};
std::string_view PixelFormatName(PixelFormat format);  // "bgr8", "mono8", "bayer_bggr8"
// Throws InputError naming `where` on an unknown name.
PixelFormat ParsePixelFormat(std::string_view name, std::string_view where);

struct SessionInfo {
  int format_version = kSessionFormatVersion;  // 1 (PNG per frame) or 2 (chunks)
  std::string rig = "studio";                  // a name for the rig
  double fps = 25.0;                           // nominal frame rate of the rig
  int width = 0;                               // frame size, the same for every camera
  int height = 0;
  PixelFormat pixel_format = PixelFormat::kBgr8;
  std::vector<std::string> cameras;  // camera names, one folder each
  std::string start_time_utc;        // ISO 8601, e.g. "2026-12-12T10:00:00Z"
  bool synthetic = false;            // written by the simulator (groundtruth/ present)
  bool has_masks = false;            // <camera>/masks/ holds a silhouette per frame
  // Free-form provenance: source URIs, performer, motion, fault settings.
  std::map<std::string, std::string> notes;

  bool IsValid(std::string* why) const;
};

struct FrameStamp {
  std::int64_t frame_index = 0;          // rig frame number; a gap is a dropped frame
  std::int64_t device_timestamp_ns = 0;  // the camera's clock (PTP, trigger counter)
  std::int64_t host_timestamp_ns = 0;    // the capture host's clock at arrival
  bool operator==(const FrameStamp&) const = default;
};

// Numeric ground-truth tables (joint positions, pose parameters): a CSV with
// a header of column names, one row per frame, first column frame_index.
struct GroundTruthTable {
  std::vector<std::string> columns;       // the first is "frame_index"
  std::vector<std::vector<double>> rows;  // each columns.size() values
};

class SessionWriter {
 public:
  // Creates `folder` (it must not exist, or be empty) with session.yaml.
  // Throws InputError naming the folder when it cannot.
  SessionWriter(const std::filesystem::path& folder, const SessionInfo& info);
  ~SessionWriter();
  SessionWriter(SessionWriter&&) noexcept;
  SessionWriter& operator=(SessionWriter&&) noexcept;

  const std::filesystem::path& folder() const;
  const SessionInfo& info() const;

  // `image`: height x width in the session's pixel format (CV_8UC3 for bgr8,
  // CV_8UC1 otherwise). `mask`: empty, or CV_8UC1 0/255 when has_masks.
  // Frame indices of one camera must increase. WriteFrame and
  // WriteGroundTruthMask may be called from several threads at once for
  // different cameras (each camera's files are its own).
  void WriteFrame(int camera, const FrameStamp& stamp, const cv::Mat& image,
                  const cv::Mat& mask = {});
  void WriteBackground(int camera, const cv::Mat& image);

  // Ground truth (synthetic sessions): a mask per camera frame and tables
  // appended row by row (each row flushed, like timestamps.csv).
  void WriteGroundTruthMask(int camera, std::int64_t frame_index, const cv::Mat& mask);
  void StartGroundTruthTable(const std::string& name, const std::vector<std::string>& columns);
  void AppendGroundTruthRow(const std::string& name, const std::vector<double>& row);
  // Path for other ground-truth files (meshes, point caches), created on demand.
  std::filesystem::path GroundTruthPath(const std::string& file_name);

  // Flushes the frames to disk (fdatasync) and records the end time and
  // frame counts in session.yaml. A session whose
  // writer died first is still readable; the reader warns that it was not
  // finished.
  void Finish();

  std::uint64_t bytes_written() const;
  std::int64_t frames_written(int camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The bytes `image` (and `mask`, when given) take in a format-2 session:
// what the recorder's disk check multiplies by the frame rate.
std::size_t StoredFrameBytes(const cv::Mat& image, PixelFormat format, const cv::Mat& mask = {});

class SessionReader {
 public:
  // Reads session.yaml and every camera's timestamps.csv. Throws InputError
  // naming the file (and line or key) when anything is missing or malformed.
  explicit SessionReader(const std::filesystem::path& folder);
  ~SessionReader();
  SessionReader(SessionReader&&) noexcept;
  SessionReader& operator=(SessionReader&&) noexcept;

  const std::filesystem::path& folder() const;
  const SessionInfo& info() const;
  int num_cameras() const;
  int CameraIndex(std::string_view name) const;  // -1 when there is none
  // Every completed frame of a camera, in order.
  const std::vector<FrameStamp>& frames(int camera) const;
  // Position of a frame index in frames(camera), or -1 when it was dropped.
  std::int64_t FindFrame(int camera, std::int64_t frame_index) const;

  // The k-th listed frame (not the frame index). Throw InputError naming the
  // file, the camera and the frame when it is missing, truncated, corrupt
  // or of the wrong size. Safe to call from several threads.
  cv::Mat ReadFrame(int camera, std::size_t k) const;
  cv::Mat ReadMask(int camera, std::size_t k) const;
  cv::Mat ReadBackground(int camera) const;

  std::filesystem::path calibration_file() const;
  bool has_ground_truth() const;
  cv::Mat ReadGroundTruthMask(int camera, std::int64_t frame_index) const;
  GroundTruthTable ReadGroundTruthTable(const std::string& name) const;
  std::filesystem::path GroundTruthPath(const std::string& file_name) const;

  // Recoverable oddities: an unfinished session, a partial last line left by
  // a crash (ignored).
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate
