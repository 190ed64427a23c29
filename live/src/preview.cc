// A live run's pictures (preview.h): the camera's image with the tracked
// template over it beside the deformed scan rendered from that camera, into
// a video (core/video_writer.h) and a contact sheet.
#include "scanimate/live/preview.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/video_writer.h"
#include "scanimate/sim/renderer.h"

namespace scanimate::live {
namespace fs = std::filesystem;
namespace {

constexpr int kSheetColumns = 2;
constexpr int kSheetGap = 4;  // pixels between the sheet's pictures
const cv::Scalar kSheetBackground(32, 32, 32);
const cv::Scalar kDroppedFrame(64, 64, 64);  // the left panel when the camera has no frame
constexpr int kShift = 4;                    // sub-pixel bits of the projected triangles

bool InByteRange(double value) { return value >= 0 && value <= 255; }

// `camera` seen at width x height instead of its own size: the same rays
// (focal lengths and principal point scaled, the pixel-centre convention
// kept; the distortion acts on normalised coordinates and stays).
Camera PanelCamera(const Camera& camera, int width, int height) {
  Camera panel = camera;
  CameraIntrinsics& k = panel.intrinsics;
  const double sx = static_cast<double>(width) / camera.intrinsics.width;
  const double sy = static_cast<double>(height) / camera.intrinsics.height;
  k.width = width;
  k.height = height;
  k.fx *= sx;
  k.fy *= sy;
  k.cx = (k.cx + 0.5) * sx - 0.5;
  k.cy = (k.cy + 0.5) * sy - 0.5;
  return panel;
}

// A line of text on a darkened box in the top-left corner.
void Label(cv::Mat& panel, const std::string& text) {
  const double scale = std::max(0.35, 0.45 * panel.rows / 240.0);
  const int thickness = panel.rows >= 480 ? 2 : 1;
  int baseline = 0;
  const cv::Size size =
      cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
  const cv::Rect box = cv::Rect(0, 0, size.width + 8, size.height + baseline + 6) &
                       cv::Rect(0, 0, panel.cols, panel.rows);
  cv::Mat behind = panel(box);
  behind.convertTo(behind, -1, 0.35);
  cv::putText(panel, text, cv::Point(4, 3 + size.height), cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), thickness, cv::LINE_AA);
}

// The largest vertex index of F (-1 when F is empty); InputError on a
// negative one.
int MaxIndex(const Triangles& F, const std::string& what) {
  if (F.size() == 0) return -1;
  if (F.minCoeff() < 0) throw InputError("preview: " + what + ": a negative vertex index");
  return F.maxCoeff();
}

// Writes `image` as PNG to a temporary name beside `file`, then renames it
// over `file`: a reader never sees part of a sheet.
void WritePngAtomically(const fs::path& file, const cv::Mat& image) {
  const std::vector<std::uint8_t> bytes = EncodePng(image);
  std::string name = file.filename().string();
  name.insert(0, 1, '.');
  name.append(".partial-").append(std::to_string(::getpid()));
  const fs::path staged = file.parent_path() / name;
  {
    std::ofstream out(staged, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(staged, ignored);
      throw InputError(file.string() + ": cannot write the contact sheet");
    }
  }
  std::error_code ec;
  fs::rename(staged, file, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(staged, ignored);
    throw InputError(file.string() + ": cannot write the contact sheet: " + ec.message());
  }
}

}  // namespace

bool PreviewOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = "preview: " + reason;
    return false;
  };
  if (camera < 0) return fail("camera must be >= 0, not " + std::to_string(camera));
  if (panel_height < 32 || panel_height > 2160)
    return fail("panel_height must be in 32..2160, not " + std::to_string(panel_height));
  if (!video.empty() && video.extension() != ".mp4" && video.extension() != ".mkv")
    return fail("video: " + video.string() + ": must end in .mp4 or .mkv");
  if (!contact_sheet.empty() && contact_sheet.extension() != ".png")
    return fail("contact_sheet: " + contact_sheet.string() + ": must end in .png");
  if (sheet_frames < 1 || sheet_frames > 64)
    return fail("sheet_frames must be in 1..64, not " + std::to_string(sheet_frames));
  if (expected_frames < 0)
    return fail("expected_frames must be >= 0, not " + std::to_string(expected_frames));
  if (!contact_sheet.empty() && expected_frames == 0)
    return fail("expected_frames must be > 0 to space the contact sheet's frames");
  if (!InByteRange(overlay_colour[0]) || !InByteRange(overlay_colour[1]) ||
      !InByteRange(overlay_colour[2]))
    return fail("overlay_colour: each of B, G, R must be in 0..255");
  if (!(overlay_opacity >= 0 && overlay_opacity <= 1))
    return fail("overlay_opacity must be in [0, 1]");
  return true;
}

struct PreviewWriter::Impl {
  const SessionReader& session;
  PreviewOptions options;
  std::string camera_name;
  Camera camera;  // the session camera at panel size
  int panel_width = 0;
  Triangles template_F;
  int template_max_index = -1;  // template_posed must have more rows
  Eigen::Index scan_vertices = 0;
  std::optional<sim::StudioRenderer> renderer;
  std::vector<sim::CameraImages> images;
  std::optional<VideoWriter> video;

  std::vector<std::int64_t> sheet_positions;  // Add calls (0-based) that go on the sheet
  std::vector<cv::Mat> sheet;
  std::int64_t added = 0;
  std::int64_t last_index = 0;
  bool last_on_sheet = false;
  cv::Mat composite;
  std::optional<PreviewSummary> summary;  // once finished

  Impl(const SessionReader& s, const PreviewOptions& o) : session(s), options(o) {}

  cv::Mat CameraPanel(std::int64_t frame_index) const;
  void DrawTemplate(cv::Mat& panel, const Vertices& V) const;
  cv::Mat Sheet() const;
};

PreviewWriter::PreviewWriter(const SessionReader& session, const Triangles& template_F,
                             const Triangles& scan_F, const Vertices& scan_rest,
                             const PreviewOptions& options)
    : impl_(std::make_unique<Impl>(session, options)) {
  Impl& p = *impl_;
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  const SessionInfo& info = session.info();
  if (options.camera >= session.num_cameras())
    throw InputError("preview: camera " + std::to_string(options.camera) + ": the session " +
                     session.folder().string() + " has " + std::to_string(session.num_cameras()) +
                     " camera(s)");
  p.camera_name = info.cameras[options.camera];
  const fs::path calibration_file = session.calibration_file();
  const Calibration calibration = ReadCalibration(calibration_file);
  const auto found = std::find_if(calibration.cameras.begin(), calibration.cameras.end(),
                                  [&](const Camera& c) { return c.name == p.camera_name; });
  if (found == calibration.cameras.end())
    throw InputError(calibration_file.string() + ": no camera '" + p.camera_name + "'");
  if (found->intrinsics.width != info.width || found->intrinsics.height != info.height)
    throw InputError(calibration_file.string() + ": " + p.camera_name + " is " +
                     std::to_string(found->intrinsics.width) + "x" +
                     std::to_string(found->intrinsics.height) + ", the session's frames " +
                     std::to_string(info.width) + "x" + std::to_string(info.height));
  p.template_F = template_F;
  p.template_max_index = MaxIndex(template_F, "the template's triangles");
  if (MaxIndex(scan_F, "the scan's triangles") >= scan_rest.rows())
    throw InputError("preview: the scan's triangles index vertex " +
                     std::to_string(scan_F.maxCoeff()) + "; it has " +
                     std::to_string(scan_rest.rows()));
  p.scan_vertices = scan_rest.rows();

  const int height = options.panel_height;
  p.panel_width = std::max(
      1, static_cast<int>(std::lround(static_cast<double>(info.width) * height / info.height)));
  p.camera = PanelCamera(*found, p.panel_width, height);
  sim::StudioOptions studio;
  studio.sensor_noise_sigma = 0;  // a clean picture of the scan
  p.renderer.emplace(Calibration{{p.camera}}, studio);
  p.renderer->SetPerformer(scan_F, scan_rest);

  if (!options.video.empty()) p.video.emplace(options.video, 2 * p.panel_width, height, info.fps);
  if (!options.contact_sheet.empty()) {
    // sheet_frames positions spread evenly from the first Add to the last.
    const std::int64_t n = options.expected_frames;
    const int count = static_cast<int>(std::min<std::int64_t>(options.sheet_frames, n));
    for (int i = 0; i < count; ++i)
      p.sheet_positions.push_back(count == 1
                                      ? (n - 1) / 2
                                      : static_cast<std::int64_t>(std::llround(
                                            static_cast<double>(i) * (n - 1) / (count - 1))));
  }
}

PreviewWriter::~PreviewWriter() = default;

cv::Mat PreviewWriter::Impl::CameraPanel(std::int64_t frame_index) const {
  const cv::Size size(panel_width, options.panel_height);
  const std::int64_t k = session.FindFrame(options.camera, frame_index);
  if (k < 0) return cv::Mat(size, CV_8UC3, kDroppedFrame);
  cv::Mat image = session.ReadFrame(options.camera, static_cast<std::size_t>(k));
  cv::Mat bgr;
  switch (session.info().pixel_format) {
    case PixelFormat::kBgr8:
      bgr = image;
      break;
    case PixelFormat::kMono8:
      cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
      break;
    case PixelFormat::kBayerBggr8:
      // OpenCV names the BGGR mosaic by its second row's pattern.
      cv::cvtColor(image, bgr, cv::COLOR_BayerRG2BGR);
      break;
  }
  if (bgr.size() == size) return bgr;
  cv::Mat scaled;
  cv::resize(bgr, scaled, size, 0, 0, size.height < bgr.rows ? cv::INTER_AREA : cv::INTER_LINEAR);
  return scaled;
}

// The template's triangles that lie in front of the camera, filled into a
// mask; the panel tinted there and the mask's outline drawn opaque.
void PreviewWriter::Impl::DrawTemplate(cv::Mat& panel, const Vertices& V) const {
  constexpr double kFar = 1 << 20;  // pixels: keeps the fixed-point corners in range
  std::vector<cv::Point> corners(static_cast<std::size_t>(V.rows()));
  std::vector<char> usable(static_cast<std::size_t>(V.rows()), 0);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    Eigen::Vector2d pixel;
    if (!camera.Project(V.row(v).transpose(), &pixel) || !pixel.allFinite() ||
        pixel.cwiseAbs().maxCoeff() > kFar)
      continue;
    usable[v] = 1;
    corners[v] = cv::Point(static_cast<int>(std::lround(pixel.x() * (1 << kShift))),
                           static_cast<int>(std::lround(pixel.y() * (1 << kShift))));
  }
  cv::Mat mask(panel.size(), CV_8UC1, cv::Scalar(0));
  for (Eigen::Index f = 0; f < template_F.rows(); ++f) {
    const int a = template_F(f, 0), b = template_F(f, 1), c = template_F(f, 2);
    if (!usable[a] || !usable[b] || !usable[c]) continue;
    const cv::Point points[3] = {corners[a], corners[b], corners[c]};
    cv::fillConvexPoly(mask, points, 3, cv::Scalar(255), cv::LINE_8, kShift);
  }
  cv::Mat tinted;
  cv::addWeighted(panel, 1 - options.overlay_opacity,
                  cv::Mat(panel.size(), CV_8UC3, options.overlay_colour), options.overlay_opacity,
                  0, tinted);
  tinted.copyTo(panel, mask);
  std::vector<std::vector<cv::Point>> outline;
  cv::findContours(mask, outline, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(panel, outline, -1, options.overlay_colour, panel.rows >= 480 ? 2 : 1,
                   cv::LINE_AA);
}

void PreviewWriter::Add(std::int64_t frame_index, const Vertices& template_posed,
                        const Vertices& scan_posed) {
  Impl& p = *impl_;
  if (p.summary) throw std::logic_error("PreviewWriter::Add after Finish");
  if (p.added > 0 && frame_index <= p.last_index)
    throw std::invalid_argument("PreviewWriter::Add: frame " + std::to_string(frame_index) +
                                " after frame " + std::to_string(p.last_index));
  const std::string frame = "frame " + std::to_string(frame_index);
  if (template_posed.rows() <= p.template_max_index)
    throw InputError("preview: " + frame + ": the template has " +
                     std::to_string(template_posed.rows()) + " vertices, its triangles use " +
                     std::to_string(p.template_max_index + 1));
  if (scan_posed.rows() != p.scan_vertices)
    throw InputError("preview: " + frame + ": the scan has " + std::to_string(scan_posed.rows()) +
                     " vertices, its rest pose " + std::to_string(p.scan_vertices));

  cv::Mat left = p.CameraPanel(frame_index);
  const bool dropped = p.session.FindFrame(p.options.camera, frame_index) < 0;
  p.DrawTemplate(left, template_posed);
  Label(left, p.camera_name + "  " + frame + (dropped ? " (dropped)" : "") + "  template");
  p.renderer->Render(scan_posed, sim::FrameConditions{}, &p.images);
  cv::Mat right = p.images.at(0).colour;
  Label(right, p.camera_name + "  " + frame + "  scan");
  cv::hconcat(left, right, p.composite);

  if (p.video) p.video->Write(p.composite);
  p.last_on_sheet = std::binary_search(p.sheet_positions.begin(), p.sheet_positions.end(), p.added);
  if (p.last_on_sheet) p.sheet.push_back(p.composite.clone());
  ++p.added;
  p.last_index = frame_index;
}

const cv::Mat& PreviewWriter::last_frame() const { return impl_->composite; }

// The kept pictures in rows of two, the last row left-aligned.
cv::Mat PreviewWriter::Impl::Sheet() const {
  const int n = static_cast<int>(sheet.size());
  const int columns = std::min(kSheetColumns, n);
  const int rows = (n + columns - 1) / columns;
  const cv::Size cell = sheet.front().size();
  cv::Mat out(rows * cell.height + (rows + 1) * kSheetGap,
              columns * cell.width + (columns + 1) * kSheetGap, CV_8UC3, kSheetBackground);
  for (int i = 0; i < n; ++i) {
    const cv::Point corner(kSheetGap + (i % columns) * (cell.width + kSheetGap),
                           kSheetGap + (i / columns) * (cell.height + kSheetGap));
    sheet[i].copyTo(out(cv::Rect(corner, cell)));
  }
  return out;
}

PreviewSummary PreviewWriter::Finish() {
  Impl& p = *impl_;
  if (p.summary) return *p.summary;
  PreviewSummary summary;
  summary.frames = p.added;
  if (p.video) {
    summary.codec = p.video->codec_name();
    p.video->Close();
  }
  if (!p.options.contact_sheet.empty() && p.added > 0) {
    // A run that ended early: its last picture ends the sheet.
    if (!p.last_on_sheet && static_cast<int>(p.sheet.size()) < p.options.sheet_frames)
      p.sheet.push_back(p.composite.clone());
    WritePngAtomically(p.options.contact_sheet, p.Sheet());
    summary.sheet_frames = static_cast<int>(p.sheet.size());
  }
  p.summary = summary;
  return summary;
}

}  // namespace scanimate::live
