#pragma once
// A live run's pictures (docs/live.md "Outputs"): a preview video (MP4) and a
// contact-sheet PNG. Each frame is two panels side by side: the session's
// image from one camera with the tracked template drawn over it, and the
// deformed scan rendered by the studio renderer (sim/renderer.h) from that
// same camera. Library `live_preview` (core, sim).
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
  int camera = 0;                      // the session camera both panels are seen from
  int panel_height = 360;              // pixels; the width follows the camera's aspect
  std::filesystem::path video;         // .mp4 to write (empty: none)
  std::filesystem::path contact_sheet; // .png to write (empty: none)
  int sheet_frames = 6;                // frames on the sheet, evenly spaced over the run
  std::int64_t expected_frames = 0;    // how many Add calls will come (to space the sheet)
  bool IsValid(std::string* why) const;
};

struct PreviewSummary {
  std::int64_t frames = 0;  // frames in the video
  std::string codec;        // the video's encoder ("libx264", "mpeg4")
  int sheet_frames = 0;     // frames on the contact sheet
};

class PreviewWriter {
 public:
  // template_F: the tracked template's triangles; scan_F and scan_rest: the
  // scan's triangles and rest vertices (the renderer's texture follows the
  // rest pose). Throws InputError on bad options or a camera the session
  // lacks, std::runtime_error when no headless OpenGL is available or the
  // video cannot be opened.
  PreviewWriter(const SessionReader& session, const Triangles& template_F, const Triangles& scan_F,
                const Vertices& scan_rest, const PreviewOptions& options);
  ~PreviewWriter();
  PreviewWriter(const PreviewWriter&) = delete;
  PreviewWriter& operator=(const PreviewWriter&) = delete;

  // One frame: the session's frame `frame_index` (the frame index of its
  // stamp) from options.camera, the template posed and the scan deformed.
  // Frames come in increasing order.
  void Add(std::int64_t frame_index, const Vertices& template_posed, const Vertices& scan_posed);
  // The last composed frame (CV_8UC3), empty before the first Add.
  const cv::Mat& last_frame() const;
  // Closes the video and writes the contact sheet.
  PreviewSummary Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::live
