#pragma once
// A live run's pictures (docs/live.md "Outputs"): a preview video (MP4) and a
// contact-sheet PNG. Each frame is two panels side by side: the session's
// image from one camera with the tracked template drawn over it, and the
// deformed scan rendered by the studio renderer (sim/renderer.h) from that
// same camera. Library `live_preview` (core, sim).
//
// Left panel: the camera's frame (a Bayer session debayered, grey as grey),
// the posed template projected by the session's calibration of that camera
// (core/camera.h, lens distortion included) over it as filled triangles
// blended in overlay_colour, with its outline. Right panel: the deformed scan
// rendered by sim::StudioRenderer from that camera, without sensor noise.
// Each panel carries a label (camera and frame index). The contact sheet
// holds sheet_frames of these pictures in a grid of two columns.
//
//   PreviewWriter preview(session, template_F, scan_F, scan_rest, options);
//   for (each frame) preview.Add(frame_index, template_posed, scan_posed);
//   PreviewSummary summary = preview.Finish();
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "scanimate/core/mesh.h"
#include "scanimate/core/session.h"

namespace scanimate::live {

struct PreviewOptions {
  int camera = 0;                       // the session camera both panels are seen from
  int panel_height = 360;               // pixels, 32..2160; the width follows the camera's aspect
  std::filesystem::path video;          // .mp4 (or lossless .mkv) to write (empty: none)
  std::filesystem::path contact_sheet;  // .png to write (empty: none)
  int sheet_frames = 6;                 // frames on the sheet (1..64), evenly spaced over the run
  std::int64_t expected_frames = 0;     // how many Add calls will come (to space the sheet;
                                        // needed, > 0, when there is a contact sheet)
  cv::Scalar overlay_colour{60, 230, 60};  // BGR (0..255) of the template drawn over the image
  double overlay_opacity = 0.4;            // of its filled triangles (0..1); the outline is opaque
  bool IsValid(std::string* why) const;
};

struct PreviewSummary {
  std::int64_t frames = 0;  // frames composed (Add calls), each in the video when there is one
  std::string codec;        // the video's encoder ("libx264", "mpeg4"; empty: no video)
  int sheet_frames = 0;     // frames on the contact sheet (0: none written)
};

class PreviewWriter {
 public:
  // `session` is borrowed: it outlives the writer. template_F: the tracked
  // template's triangles (#F by 3); scan_F and scan_rest: the scan's
  // triangles and rest vertices (#V by 3; the renderer's texture follows the
  // rest pose). Throws InputError on bad options, a camera the session or
  // its calibration lacks, or triangles indexing past the scan's vertices;
  // std::runtime_error when no headless OpenGL is available or the video
  // cannot be opened (a build without FFmpeg has none).
  PreviewWriter(const SessionReader& session, const Triangles& template_F, const Triangles& scan_F,
                const Vertices& scan_rest, const PreviewOptions& options);
  ~PreviewWriter();
  PreviewWriter(const PreviewWriter&) = delete;
  PreviewWriter& operator=(const PreviewWriter&) = delete;

  // One frame: the session's frame `frame_index` (the frame index of its
  // stamp) from options.camera, the template posed and the scan deformed.
  // Frames come in increasing order (std::invalid_argument otherwise). A
  // frame the camera dropped shows a grey image under the template.
  // template_posed: #V by 3, every vertex template_F indexes; scan_posed:
  // scan_rest's rows (InputError otherwise).
  void Add(std::int64_t frame_index, const Vertices& template_posed, const Vertices& scan_posed);
  // The last composed frame (CV_8UC3), empty before the first Add.
  const cv::Mat& last_frame() const;
  // Closes the video and writes the contact sheet (PNG, staged beside and
  // renamed into place; the last frame completes it when the run ended
  // early). Throws std::runtime_error when the video cannot be finished,
  // InputError when the sheet cannot be written. Again: the same summary.
  PreviewSummary Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::live
