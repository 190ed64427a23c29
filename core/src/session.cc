#include "scanimate/core/session.h"

#include <fcntl.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>

#include "file_util.h"
#include "frame_store.h"
#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"

namespace scanimate {
namespace fs = std::filesystem;
namespace {

constexpr const char* kSessionFile = "session.yaml";
constexpr const char* kTimestampsFile = "timestamps.csv";
constexpr const char* kTimestampsHeader = "frame_index,device_timestamp_ns,host_timestamp_ns";
// Format 2: the timestamps are the index of the camera's chunk files too.
constexpr const char* kIndexHeader =
    "frame_index,device_timestamp_ns,host_timestamp_ns,chunk,offset,frame_bytes,mask_bytes";
constexpr const char* kFrameChunkStem = "frames";
// Format 2's ground-truth masks: groundtruth/masks/<camera>/index.csv + masks-*.zst.
constexpr const char* kMaskIndexFile = "index.csv";
constexpr const char* kMaskIndexHeader = "frame_index,chunk,offset,mask_bytes";
constexpr const char* kMaskChunkStem = "masks";
// An index entry may not claim more than a frame could ever code to (so a
// damaged index cannot make the reader allocate gigabytes).
constexpr std::int64_t kMaxChunk = 999999;
constexpr const char* kGroundTruthFolder = "groundtruth";

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw InputError(path.string() + ": " + what);
}

std::string FrameFileName(std::int64_t frame_index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(frame_index));
  return name;
}

std::string UtcNow() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

bool IsValidName(const std::string& name) {
  if (name.empty() || name == "." || name == ".." || name == "background" ||
      name == kGroundTruthFolder)
    return false;
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      return false;
  }
  return true;
}

int OpenForAppend(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  if (fd < 0) Fail(path, std::string("cannot open for writing: ") + std::strerror(errno));
  return fd;
}

std::string FormatDouble(double value) {
  char text[40];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, value);
  return std::string(text, ec == std::errc() ? end : text);
}

YAML::Node SessionYaml(const SessionInfo& info) {
  YAML::Node node;
  node["format"] = "scanimate-session";
  node["format_version"] = info.format_version;
  node["rig"] = info.rig;
  node["fps"] = info.fps;
  node["width"] = info.width;
  node["height"] = info.height;
  node["pixel_format"] = std::string(PixelFormatName(info.pixel_format));
  node["start_time_utc"] = info.start_time_utc;
  node["synthetic"] = info.synthetic;
  node["has_masks"] = info.has_masks;
  for (const std::string& camera : info.cameras) node["cameras"].push_back(camera);
  for (const auto& [key, value] : info.notes) node["notes"][key] = value;
  return node;
}

std::string ToText(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return std::string(out.c_str()) + "\n";
}

// session.yaml through the config reader: a mistake names the file, the
// value's line and the key. `finished` is false for a session whose writer
// never called Finish.
SessionInfo ParseSessionYaml(const fs::path& file, bool* finished) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    Fail(file, "missing or unreadable (is this a session folder?)");
  const ConfigNode root = LoadConfig(file);
  if (!root.IsMap()) Fail(file, "not a session description (expected a YAML map)");
  if (root.Required("format").AsString() != "scanimate-session")
    root["format"].Fail("is not 'scanimate-session'");
  SessionInfo info;
  info.format_version = static_cast<int>(root.Required("format_version").AsInteger(0, 1 << 30));
  if (info.format_version < 1 || info.format_version > kSessionFormatVersion) {
    root["format_version"].Fail(std::to_string(info.format_version) +
                                " is not supported (this build reads 1 to " +
                                std::to_string(kSessionFormatVersion) + ")");
  }
  info.rig = root.Required("rig").AsString();
  info.fps = root.Required("fps").AsNumber(1e-3, 1000);
  info.width = static_cast<int>(root.Required("width").AsInteger(1, 16384));
  info.height = static_cast<int>(root.Required("height").AsInteger(1, 16384));
  const ConfigNode format = root.Required("pixel_format");
  info.pixel_format = ParsePixelFormat(
      format.AsString(), file.string() + ":" + std::to_string(format.line()) + ": pixel_format");
  info.start_time_utc = root.Required("start_time_utc").AsString();
  info.synthetic = root.Required("synthetic").AsBool();
  info.has_masks = root.Required("has_masks").AsBool();
  info.cameras = root.Required("cameras").AsStrings();
  if (root.Has("notes")) info.notes = root["notes"].AsStringMap();
  *finished = root.Bool("finished", false);
  std::string why;
  if (!info.IsValid(&why)) Fail(file, why);
  return info;
}

// One parsed line of an index (timestamps.csv or a mask index): its
// integers and its line number, for messages.
struct IndexLine {
  std::array<std::int64_t, 7> values{};
  int line = 0;
};

// Parses an index of `columns` integers per line under `header`. A last line
// without its newline is what a crash mid-append would leave: it is ignored
// with a warning. Anything else malformed is an error naming the line. The
// first column (frame_index) must increase.
std::vector<IndexLine> ReadIndex(const fs::path& file, std::string_view header, int columns,
                                 std::vector<std::string>* warnings) {
  std::ifstream in(file, std::ios::binary);
  if (!in) Fail(file, "missing or unreadable");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  std::vector<IndexLine> lines;
  std::size_t begin = 0;
  int line_number = 0;
  const std::string expected = "expected " + std::to_string(columns) + " integers, got '";
  while (begin < text.size()) {
    ++line_number;
    const std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) {
      warnings->push_back(file.string() + ":" + std::to_string(line_number) +
                          ": partial last line ignored (the writer was interrupted)");
      break;
    }
    std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = file.string() + ":" + std::to_string(line_number);
    if (line_number == 1) {
      if (line != header)
        throw InputError(where + ": expected the header '" + std::string(header) + "'");
      continue;
    }
    IndexLine parsed;
    parsed.line = line_number;
    const char* p = line.data();
    const char* const line_end = line.data() + line.size();
    for (int k = 0; k < columns; ++k) {
      const auto [next, ec] = std::from_chars(p, line_end, parsed.values[k]);
      if (ec != std::errc()) throw InputError(where + ": " + expected + std::string(line) + "'");
      p = next;
      if (k + 1 < columns) {
        if (p == line_end || *p != ',')
          throw InputError(where + ": " + expected + std::string(line) + "'");
        ++p;
      }
    }
    if (p != line_end)
      throw InputError(where + ": trailing characters in '" + std::string(line) + "'");
    if (!lines.empty() && parsed.values[0] <= lines.back().values[0]) {
      throw InputError(where + ": frame_index " + std::to_string(parsed.values[0]) +
                       " does not increase");
    }
    lines.push_back(parsed);
  }
  if (line_number == 0) Fail(file, "empty (no header)");
  return lines;
}

cv::Mat ReadImage(const fs::path& file, ImageColour colour, int width, int height, int type,
                  const std::string& context) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) Fail(file, "missing" + context);
  std::string why;
  const cv::Mat image = ReadImageFile(file, colour, &why);
  if (image.empty()) Fail(file, "cannot be decoded (" + why + ")" + context);
  if (image.cols != width || image.rows != height || image.type() != type) {
    Fail(file, "is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + " with " +
                   std::to_string(image.channels()) + " channel(s), expected " +
                   std::to_string(width) + "x" + std::to_string(height) + context);
  }
  return image;
}

int ImageType(PixelFormat format) { return format == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1; }
ImageColour ColourOf(PixelFormat format) {
  return format == PixelFormat::kBgr8 ? ImageColour::kBgr : ImageColour::kGrey;
}

}  // namespace

std::string_view PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBgr8:
      return "bgr8";
    case PixelFormat::kMono8:
      return "mono8";
    case PixelFormat::kBayerBggr8:
      return "bayer_bggr8";
  }
  return "?";
}

PixelFormat ParsePixelFormat(std::string_view name, std::string_view where) {
  for (PixelFormat format : {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerBggr8}) {
    if (PixelFormatName(format) == name) return format;
  }
  throw InputError(std::string(where) + ": unknown pixel format '" + std::string(name) +
                   "' (expected bgr8, mono8 or bayer_bggr8)");
}

bool SessionInfo::IsValid(std::string* why) const {
  auto fail = [why](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  if (format_version < 1 || format_version > kSessionFormatVersion)
    return fail("format_version " + std::to_string(format_version) + " cannot be written");
  if (!(fps > 0 && fps <= 1000)) return fail("fps must be in (0, 1000], got " + FormatDouble(fps));
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    return fail("frame size " + std::to_string(width) + "x" + std::to_string(height) +
                " is not valid");
  }
  if (cameras.empty()) return fail("a session needs at least one camera");
  std::set<std::string> seen;
  for (const std::string& camera : cameras) {
    if (!IsValidName(camera))
      return fail("camera name '" + camera + "' is not a valid folder name");
    if (!seen.insert(camera).second) return fail("camera name '" + camera + "' appears twice");
  }
  return true;
}

std::size_t StoredFrameBytes(const cv::Mat& image, PixelFormat format, const cv::Mat& mask) {
  std::string bytes;
  internal::EncodeImage(
      image, internal::PredictionStep(image.type(), format == PixelFormat::kBayerBggr8), &bytes);
  if (!mask.empty()) internal::EncodeImage(mask, 0, &bytes);
  return bytes.size();
}

// ---------------------------------------------------------------- writer --

struct SessionWriter::Impl {
  struct Camera {
    fs::path folder;
    int timestamps_fd = -1;
    std::int64_t last_frame_index = -1;
    std::int64_t frames = 0;
    std::unique_ptr<internal::ChunkAppender> chunks;  // format 2
    // Format 2's ground-truth masks of this camera, opened on the first.
    std::unique_ptr<internal::ChunkAppender> mask_chunks;
    int mask_index_fd = -1;
  };
  struct Table {
    int fd = -1;
    std::size_t columns = 0;
    fs::path path;
  };

  fs::path folder;
  SessionInfo info;
  std::vector<Camera> cameras;
  std::map<std::string, Table> tables;
  std::atomic<std::uint64_t> bytes{0};  // cameras write from their own threads
  bool finished = false;

  bool chunked() const { return info.format_version >= 2; }
  int prediction_step() const {
    return internal::PredictionStep(ImageType(info.pixel_format),
                                    info.pixel_format == PixelFormat::kBayerBggr8);
  }

  ~Impl() {
    for (Camera& camera : cameras) {
      if (camera.timestamps_fd >= 0) ::close(camera.timestamps_fd);
      if (camera.mask_index_fd >= 0) ::close(camera.mask_index_fd);
    }
    for (auto& [name, table] : tables) {
      if (table.fd >= 0) ::close(table.fd);
    }
  }

  const Camera& CameraAt(int camera) const {
    if (camera < 0 || camera >= static_cast<int>(cameras.size())) {
      throw std::out_of_range("session writer: camera " + std::to_string(camera) + " out of range");
    }
    return cameras[camera];
  }

  void WritePng(const fs::path& path, const cv::Mat& image) {
    fs::create_directories(path.parent_path());
    const std::vector<uchar> png = EncodePng(image);
    internal::WriteFileAtomically(
        path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()),
        internal::Durability::kProcessCrash);
    bytes += png.size();
  }

  void CheckImage(const cv::Mat& image, int type, const char* what) const {
    if (image.cols != info.width || image.rows != info.height || image.type() != type) {
      throw std::invalid_argument(std::string("session writer: ") + what + " is " +
                                  std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                  " of type " + std::to_string(image.type()) +
                                  ", the session expects " + std::to_string(info.width) + "x" +
                                  std::to_string(info.height) + " of type " + std::to_string(type));
    }
  }
};

SessionWriter::SessionWriter(const fs::path& folder, const SessionInfo& info_in)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!info_in.IsValid(&why)) throw InputError(folder.string() + ": " + why);
  std::error_code ec;
  if (fs::exists(folder, ec) && !fs::is_empty(folder, ec))
    Fail(folder, "already exists and is not empty");
  fs::create_directories(folder, ec);
  if (ec) Fail(folder, "cannot create the session folder: " + ec.message());
  impl_->folder = folder;
  impl_->info = info_in;
  if (impl_->info.start_time_utc.empty()) impl_->info.start_time_utc = UtcNow();
  YAML::Node yaml = SessionYaml(impl_->info);
  yaml["finished"] = false;
  internal::WriteFileAtomically(folder / kSessionFile, ToText(yaml));
  for (const std::string& name : impl_->info.cameras) {
    Impl::Camera camera;
    camera.folder = folder / name;
    if (impl_->chunked()) {
      fs::create_directories(camera.folder);
      camera.chunks = std::make_unique<internal::ChunkAppender>(camera.folder, kFrameChunkStem);
    } else {
      fs::create_directories(camera.folder / "frames");
      if (impl_->info.has_masks) fs::create_directories(camera.folder / "masks");
    }
    const fs::path timestamps = camera.folder / kTimestampsFile;
    camera.timestamps_fd = OpenForAppend(timestamps);
    internal::AppendLine(camera.timestamps_fd,
                         std::string(impl_->chunked() ? kIndexHeader : kTimestampsHeader) + "\n",
                         timestamps);
    impl_->cameras.push_back(std::move(camera));
  }
}

SessionWriter::~SessionWriter() = default;
SessionWriter::SessionWriter(SessionWriter&&) noexcept = default;
SessionWriter& SessionWriter::operator=(SessionWriter&&) noexcept = default;

const fs::path& SessionWriter::folder() const { return impl_->folder; }
const SessionInfo& SessionWriter::info() const { return impl_->info; }
std::uint64_t SessionWriter::bytes_written() const { return impl_->bytes; }
std::int64_t SessionWriter::frames_written(int camera) const {
  return impl_->CameraAt(camera).frames;
}

void SessionWriter::WriteFrame(int camera_index, const FrameStamp& stamp, const cv::Mat& image,
                               const cv::Mat& mask) {
  Impl::Camera& camera = const_cast<Impl::Camera&>(impl_->CameraAt(camera_index));
  if (stamp.frame_index <= camera.last_frame_index) {
    throw std::invalid_argument("session writer: frame index " + std::to_string(stamp.frame_index) +
                                " of camera " + impl_->info.cameras[camera_index] +
                                " does not increase");
  }
  impl_->CheckImage(image, ImageType(impl_->info.pixel_format), "frame");
  if (impl_->info.has_masks) {
    impl_->CheckImage(mask, CV_8UC1, "mask");
  } else if (!mask.empty()) {
    throw std::invalid_argument("session writer: a mask was given but the session has no masks");
  }
  std::string line = std::to_string(stamp.frame_index) + "," +
                     std::to_string(stamp.device_timestamp_ns) + "," +
                     std::to_string(stamp.host_timestamp_ns);
  if (impl_->chunked()) {
    // The record first, then its index line: a kill between the two leaves
    // an unlisted tail in the chunk, never a listed frame without data.
    thread_local std::string frame_bytes, mask_bytes;
    frame_bytes.clear();
    mask_bytes.clear();
    internal::EncodeImage(image, impl_->prediction_step(), &frame_bytes);
    if (impl_->info.has_masks) internal::EncodeImage(mask, 0, &mask_bytes);
    const internal::ChunkAppender::Location at = camera.chunks->Append(frame_bytes, mask_bytes);
    line += "," + std::to_string(at.chunk) + "," + std::to_string(at.offset) + "," +
            std::to_string(frame_bytes.size()) + "," + std::to_string(mask_bytes.size());
    impl_->bytes += frame_bytes.size() + mask_bytes.size();
  } else {
    const std::string name = FrameFileName(stamp.frame_index);
    impl_->WritePng(camera.folder / "frames" / name, image);
    if (impl_->info.has_masks) impl_->WritePng(camera.folder / "masks" / name, mask);
  }
  line += "\n";
  internal::AppendLine(camera.timestamps_fd, line, camera.folder / kTimestampsFile);
  impl_->bytes += line.size();
  camera.last_frame_index = stamp.frame_index;
  ++camera.frames;
}

void SessionWriter::WriteBackground(int camera, const cv::Mat& image) {
  impl_->CameraAt(camera);
  impl_->CheckImage(image, ImageType(impl_->info.pixel_format), "background plate");
  impl_->WritePng(impl_->folder / "background" / (impl_->info.cameras[camera] + ".png"), image);
}

void SessionWriter::WriteGroundTruthMask(int camera, std::int64_t frame_index,
                                         const cv::Mat& mask) {
  Impl::Camera& entry = const_cast<Impl::Camera&>(impl_->CameraAt(camera));
  impl_->CheckImage(mask, CV_8UC1, "ground-truth mask");
  if (impl_->chunked()) {
    const fs::path folder =
        impl_->folder / kGroundTruthFolder / "masks" / impl_->info.cameras[camera];
    const fs::path index = folder / kMaskIndexFile;
    if (!entry.mask_chunks) {
      fs::create_directories(folder);
      entry.mask_chunks = std::make_unique<internal::ChunkAppender>(folder, kMaskChunkStem);
      entry.mask_index_fd = OpenForAppend(index);
      internal::AppendLine(entry.mask_index_fd, std::string(kMaskIndexHeader) + "\n", index);
    }
    thread_local std::string bytes;
    bytes.clear();
    internal::EncodeImage(mask, 0, &bytes);
    const internal::ChunkAppender::Location at = entry.mask_chunks->Append(bytes, {});
    internal::AppendLine(entry.mask_index_fd,
                         std::to_string(frame_index) + "," + std::to_string(at.chunk) + "," +
                             std::to_string(at.offset) + "," + std::to_string(bytes.size()) + "\n",
                         index);
    impl_->bytes += bytes.size();
    return;
  }
  impl_->WritePng(impl_->folder / kGroundTruthFolder / "masks" / impl_->info.cameras[camera] /
                      FrameFileName(frame_index),
                  mask);
}

void SessionWriter::StartGroundTruthTable(const std::string& name,
                                          const std::vector<std::string>& columns) {
  if (!IsValidName(name) || impl_->tables.count(name)) {
    throw std::invalid_argument("session writer: bad or repeated ground-truth table '" + name +
                                "'");
  }
  if (columns.empty() || columns.front() != "frame_index") {
    throw std::invalid_argument(
        "session writer: a ground-truth table starts with the column frame_index");
  }
  Impl::Table table;
  table.path = GroundTruthPath(name + ".csv");
  table.fd = OpenForAppend(table.path);
  table.columns = columns.size();
  std::string header;
  for (const std::string& column : columns) {
    if (!header.empty()) header += ',';
    header += column;
  }
  internal::AppendLine(table.fd, header + "\n", table.path);
  impl_->tables[name] = table;
}

void SessionWriter::AppendGroundTruthRow(const std::string& name, const std::vector<double>& row) {
  const auto it = impl_->tables.find(name);
  if (it == impl_->tables.end())
    throw std::invalid_argument("session writer: no ground-truth table '" + name + "'");
  if (row.size() != it->second.columns) {
    throw std::invalid_argument("session writer: table '" + name + "' has " +
                                std::to_string(it->second.columns) + " columns, row has " +
                                std::to_string(row.size()));
  }
  std::string line;
  for (double value : row) {
    if (!line.empty()) line += ',';
    line += FormatDouble(value);
  }
  line += "\n";
  internal::AppendLine(it->second.fd, line, it->second.path);
  impl_->bytes += line.size();
}

fs::path SessionWriter::GroundTruthPath(const std::string& file_name) {
  const fs::path folder = impl_->folder / kGroundTruthFolder;
  fs::create_directories(folder);
  return folder / file_name;
}

void SessionWriter::Finish() {
  // A finished session is on the disk, not only in the page cache: the
  // chunks and indexes are flushed before session.yaml says finished.
  for (Impl::Camera& camera : impl_->cameras) {
    if (camera.chunks) camera.chunks->Sync();
    if (camera.mask_chunks) camera.mask_chunks->Sync();
    if (camera.timestamps_fd >= 0) ::fdatasync(camera.timestamps_fd);
    if (camera.mask_index_fd >= 0) ::fdatasync(camera.mask_index_fd);
  }
  YAML::Node yaml = SessionYaml(impl_->info);
  yaml["finished"] = true;
  yaml["end_time_utc"] = UtcNow();
  for (std::size_t c = 0; c < impl_->cameras.size(); ++c) {
    yaml["frames"][impl_->info.cameras[c]] = impl_->cameras[c].frames;
  }
  internal::WriteFileAtomically(impl_->folder / kSessionFile, ToText(yaml));
  impl_->finished = true;
}

// ---------------------------------------------------------------- reader --

namespace {

// Every opener of a session (replay://, scan, the offline tools) shows its
// warnings: logged here once per process each (eight replay cameras open
// one session eight times).
void LogWarnings(const std::vector<std::string>& warnings) {
  static std::mutex mutex;
  static std::set<std::string> logged;
  std::lock_guard lock(mutex);
  for (const std::string& warning : warnings) {
    if (logged.insert(warning).second) spdlog::warn("{}", warning);
  }
}

// Where a format-2 frame is: its record in the camera's chunks.
struct StoredFrame {
  std::int64_t chunk = 0;
  std::uint64_t offset = 0;
  std::size_t frame_bytes = 0;
  std::size_t mask_bytes = 0;
};

// Checks an index line's location fields; `coded_limit` bounds the sizes.
StoredFrame ParseLocation(const IndexLine& line, int first, bool with_mask, std::size_t limit,
                          const fs::path& file) {
  const std::string where = file.string() + ":" + std::to_string(line.line);
  StoredFrame stored;
  const std::int64_t chunk = line.values[first];
  const std::int64_t offset = line.values[first + 1];
  const std::int64_t frame_bytes = line.values[first + 2];
  const std::int64_t mask_bytes = with_mask ? line.values[first + 3] : -1;
  if (chunk < 0 || chunk > kMaxChunk)
    throw InputError(where + ": chunk " + std::to_string(chunk) + " is out of range");
  if (offset < 0 || static_cast<std::uint64_t>(offset) >= internal::ChunkAppender::kChunkLimitBytes)
    throw InputError(where + ": offset " + std::to_string(offset) + " is out of range");
  auto size_ok = [limit](std::int64_t n) {
    return n > 0 && static_cast<std::uint64_t>(n) <= limit;
  };
  if (!size_ok(frame_bytes)) {
    throw InputError(where + ": " + (with_mask ? "frame_bytes " : "mask_bytes ") +
                     std::to_string(frame_bytes) + " is out of range");
  }
  stored.chunk = chunk;
  stored.offset = static_cast<std::uint64_t>(offset);
  stored.frame_bytes = static_cast<std::size_t>(frame_bytes);
  if (with_mask && mask_bytes != 0) {
    if (!size_ok(mask_bytes))
      throw InputError(where + ": mask_bytes " + std::to_string(mask_bytes) + " is out of range");
    stored.mask_bytes = static_cast<std::size_t>(mask_bytes);
  }
  return stored;
}

// The most a coded image of `bytes` pixels' bytes may take (zstd's bound).
std::size_t CodedLimit(std::size_t bytes) { return bytes + bytes / 64 + 4096; }

}  // namespace

struct SessionReader::Impl {
  fs::path folder;
  SessionInfo info;
  std::vector<std::vector<FrameStamp>> frames;
  std::vector<std::string> warnings;
  // Format 2: where each listed frame is, and the chunk files per camera.
  std::vector<std::vector<StoredFrame>> stored;
  std::vector<std::unique_ptr<internal::ChunkReader>> chunks;
  // Format 2's ground-truth masks, read on first use per camera.
  struct MaskIndex {
    std::map<std::int64_t, StoredFrame> frames;
    std::unique_ptr<internal::ChunkReader> chunks;
  };
  mutable std::mutex mask_mutex;
  mutable std::map<int, MaskIndex> mask_indexes;

  bool chunked() const { return info.format_version >= 2; }
  int prediction_step() const {
    return internal::PredictionStep(ImageType(info.pixel_format),
                                    info.pixel_format == PixelFormat::kBayerBggr8);
  }

  // Reads and decodes a format-2 image; errors name the chunk, the camera
  // and the frame.
  cv::Mat ReadStored(const internal::ChunkReader& reader, std::int64_t chunk, std::uint64_t offset,
                     std::size_t size, int type, int prediction, int camera,
                     std::int64_t frame_index, const char* what) const {
    thread_local std::string bytes;
    std::string why;
    cv::Mat image(info.height, info.width, type);
    if (!reader.Read(chunk, offset, size, &bytes, &why) ||
        !internal::DecodeImage(bytes, prediction, &image, &why)) {
      throw InputError(reader.path(chunk).string() + ": camera " + info.cameras[camera] +
                       ", frame " + std::to_string(frame_index) + ": " + what + " " + why);
    }
    return image;
  }

  void CheckCamera(int camera) const {
    if (camera < 0 || camera >= static_cast<int>(frames.size())) {
      throw std::out_of_range("session reader: camera " + std::to_string(camera) + " out of range");
    }
  }
  void CheckFrame(int camera, std::size_t k) const {
    CheckCamera(camera);
    if (k >= frames[camera].size()) {
      throw std::out_of_range("session reader: frame " + std::to_string(k) + " of camera " +
                              info.cameras[camera] + " out of range");
    }
  }
};

SessionReader::SessionReader(const fs::path& folder) : impl_(std::make_unique<Impl>()) {
  impl_->folder = folder;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) Fail(folder, "is not a session folder (no such directory)");
  const fs::path session_file = folder / kSessionFile;
  bool finished = false;
  impl_->info = ParseSessionYaml(session_file, &finished);
  if (!finished) {
    impl_->warnings.push_back(session_file.string() +
                              ": the session was not finished (interrupted recording?)");
  }
  for (const std::string& camera : impl_->info.cameras) {
    const fs::path camera_folder = folder / camera;
    if (!fs::is_directory(camera_folder, ec))
      Fail(camera_folder, "missing camera folder (listed in session.yaml)");
    const fs::path index = camera_folder / kTimestampsFile;
    const bool chunked = impl_->chunked();
    const std::vector<IndexLine> lines = ReadIndex(
        index, chunked ? kIndexHeader : kTimestampsHeader, chunked ? 7 : 3, &impl_->warnings);
    std::vector<FrameStamp>& stamps = impl_->frames.emplace_back();
    stamps.reserve(lines.size());
    for (const IndexLine& line : lines)
      stamps.push_back(FrameStamp{line.values[0], line.values[1], line.values[2]});
    if (chunked) {
      const std::size_t pixels = static_cast<std::size_t>(impl_->info.width) * impl_->info.height;
      const std::size_t limit =
          CodedLimit(pixels * (ImageType(impl_->info.pixel_format) == CV_8UC3 ? 3 : 1));
      std::vector<StoredFrame>& stored = impl_->stored.emplace_back();
      stored.reserve(lines.size());
      for (const IndexLine& line : lines) {
        stored.push_back(ParseLocation(line, 3, true, limit, index));
        if ((stored.back().mask_bytes > 0) != impl_->info.has_masks) {
          throw InputError(index.string() + ":" + std::to_string(line.line) + ": mask_bytes " +
                           (impl_->info.has_masks ? "is 0 but the session has masks"
                                                  : "is not 0 but the session has no masks"));
        }
      }
      impl_->chunks.push_back(
          std::make_unique<internal::ChunkReader>(camera_folder, kFrameChunkStem));
    }
  }
  LogWarnings(impl_->warnings);
}

SessionReader::~SessionReader() = default;
SessionReader::SessionReader(SessionReader&&) noexcept = default;
SessionReader& SessionReader::operator=(SessionReader&&) noexcept = default;

const fs::path& SessionReader::folder() const { return impl_->folder; }
const SessionInfo& SessionReader::info() const { return impl_->info; }
int SessionReader::num_cameras() const { return static_cast<int>(impl_->info.cameras.size()); }
const std::vector<std::string>& SessionReader::warnings() const { return impl_->warnings; }

int SessionReader::CameraIndex(std::string_view name) const {
  for (int c = 0; c < num_cameras(); ++c) {
    if (impl_->info.cameras[c] == name) return c;
  }
  return -1;
}

const std::vector<FrameStamp>& SessionReader::frames(int camera) const {
  impl_->CheckCamera(camera);
  return impl_->frames[camera];
}

std::int64_t SessionReader::FindFrame(int camera, std::int64_t frame_index) const {
  const std::vector<FrameStamp>& list = frames(camera);
  const auto it = std::lower_bound(
      list.begin(), list.end(), frame_index,
      [](const FrameStamp& stamp, std::int64_t index) { return stamp.frame_index < index; });
  if (it == list.end() || it->frame_index != frame_index) return -1;
  return it - list.begin();
}

cv::Mat SessionReader::ReadFrame(int camera, std::size_t k) const {
  impl_->CheckFrame(camera, k);
  const SessionInfo& info = impl_->info;
  if (impl_->chunked()) {
    const StoredFrame& at = impl_->stored[camera][k];
    return impl_->ReadStored(*impl_->chunks[camera], at.chunk, at.offset, at.frame_bytes,
                             ImageType(info.pixel_format), impl_->prediction_step(), camera,
                             impl_->frames[camera][k].frame_index, "image");
  }
  return ReadImage(impl_->folder / info.cameras[camera] / "frames" /
                       FrameFileName(impl_->frames[camera][k].frame_index),
                   ColourOf(info.pixel_format), info.width, info.height,
                   ImageType(info.pixel_format),
                   " (listed in " + info.cameras[camera] + "/timestamps.csv)");
}

cv::Mat SessionReader::ReadMask(int camera, std::size_t k) const {
  impl_->CheckFrame(camera, k);
  const SessionInfo& info = impl_->info;
  if (!info.has_masks) throw InputError(impl_->folder.string() + ": the session has no masks");
  if (impl_->chunked()) {
    const StoredFrame& at = impl_->stored[camera][k];
    return impl_->ReadStored(*impl_->chunks[camera], at.chunk, at.offset + at.frame_bytes,
                             at.mask_bytes, CV_8UC1, 0, camera,
                             impl_->frames[camera][k].frame_index, "mask");
  }
  return ReadImage(impl_->folder / info.cameras[camera] / "masks" /
                       FrameFileName(impl_->frames[camera][k].frame_index),
                   ImageColour::kGrey, info.width, info.height, CV_8UC1,
                   " (listed in " + info.cameras[camera] + "/timestamps.csv)");
}

cv::Mat SessionReader::ReadBackground(int camera) const {
  impl_->CheckCamera(camera);
  const SessionInfo& info = impl_->info;
  return ReadImage(impl_->folder / "background" / (info.cameras[camera] + ".png"),
                   ColourOf(info.pixel_format), info.width, info.height,
                   ImageType(info.pixel_format), "");
}

fs::path SessionReader::calibration_file() const { return impl_->folder / "calibration.yaml"; }

bool SessionReader::has_ground_truth() const {
  std::error_code ec;
  return fs::is_directory(impl_->folder / kGroundTruthFolder, ec);
}

cv::Mat SessionReader::ReadGroundTruthMask(int camera, std::int64_t frame_index) const {
  impl_->CheckCamera(camera);
  const SessionInfo& info = impl_->info;
  if (impl_->chunked()) {
    const fs::path folder = impl_->folder / kGroundTruthFolder / "masks" / info.cameras[camera];
    const Impl::MaskIndex* index = nullptr;
    {
      std::lock_guard lock(impl_->mask_mutex);
      auto it = impl_->mask_indexes.find(camera);
      if (it == impl_->mask_indexes.end()) {
        Impl::MaskIndex loaded;
        const fs::path file = folder / kMaskIndexFile;
        const std::size_t limit = CodedLimit(static_cast<std::size_t>(info.width) * info.height);
        for (const IndexLine& line : ReadIndex(file, kMaskIndexHeader, 4, &impl_->warnings))
          loaded.frames[line.values[0]] = ParseLocation(line, 1, false, limit, file);
        loaded.chunks = std::make_unique<internal::ChunkReader>(folder, kMaskChunkStem);
        it = impl_->mask_indexes.emplace(camera, std::move(loaded)).first;
      }
      index = &it->second;
    }
    const auto found = index->frames.find(frame_index);
    if (found == index->frames.end()) {
      throw InputError((folder / kMaskIndexFile).string() + ": camera " + info.cameras[camera] +
                       ", frame " + std::to_string(frame_index) + ": no ground-truth mask");
    }
    return impl_->ReadStored(*index->chunks, found->second.chunk, found->second.offset,
                             found->second.frame_bytes, CV_8UC1, 0, camera, frame_index,
                             "ground-truth mask");
  }
  return ReadImage(impl_->folder / kGroundTruthFolder / "masks" / info.cameras[camera] /
                       FrameFileName(frame_index),
                   ImageColour::kGrey, info.width, info.height, CV_8UC1, "");
}

fs::path SessionReader::GroundTruthPath(const std::string& file_name) const {
  return impl_->folder / kGroundTruthFolder / file_name;
}

GroundTruthTable SessionReader::ReadGroundTruthTable(const std::string& name) const {
  const fs::path file = GroundTruthPath(name + ".csv");
  std::ifstream in(file);
  if (!in) Fail(file, "missing or unreadable");
  GroundTruthTable table;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const bool complete = !in.eof();
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = file.string() + ":" + std::to_string(line_number);
    if (line_number == 1) {
      std::stringstream header(line);
      for (std::string column; std::getline(header, column, ',');) table.columns.push_back(column);
      if (table.columns.empty() || table.columns.front() != "frame_index") {
        throw InputError(where + ": expected a header starting with frame_index");
      }
      continue;
    }
    if (!complete) {
      impl_->warnings.push_back(where + ": partial last line ignored (the writer was interrupted)");
      break;
    }
    std::vector<double> row;
    const char* p = line.data();
    const char* const end = line.data() + line.size();
    while (p <= end) {
      double value = 0;
      const auto [next, ec] = std::from_chars(p, end, value);
      if (ec != std::errc())
        throw InputError(where + ": column " + std::to_string(row.size() + 1) + " is not a number");
      row.push_back(value);
      p = next;
      if (p == end) break;
      if (*p != ',')
        throw InputError(where + ": expected ',' after column " + std::to_string(row.size()));
      ++p;
    }
    if (row.size() != table.columns.size()) {
      throw InputError(where + ": " + std::to_string(row.size()) + " values, the header has " +
                       std::to_string(table.columns.size()));
    }
    table.rows.push_back(std::move(row));
  }
  if (line_number == 0) Fail(file, "empty (no header)");
  return table;
}

}  // namespace scanimate
