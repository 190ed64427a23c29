#pragma once
// The pure parts of the device backends, apart so they are unit-tested
// without a device: format and frame-rate negotiation (V4L2, libcamera),
// Bayer pattern mapping (aravis) and frame decoding (YUYV, MJPEG, RGB).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "scanimate/acquisition/camera.h"

namespace scanimate::acquisition {

// Byte layouts the backends can turn into BGR8 (or mono8).
enum class RawFormat {
  kYuyv,    // packed 4:2:2, Y0 U Y1 V (V4L2 YUYV, libcamera YUYV)
  kMjpeg,   // one JPEG per frame (V4L2 MJPG, libcamera MJPEG)
  kBgr24,   // bytes B G R (V4L2 BGR3, libcamera RGB888)
  kRgb24,   // bytes R G B (V4L2 RGB3, libcamera BGR888)
  kBgrx32,  // bytes B G R X (libcamera XRGB8888)
  kGrey,    // 8-bit luminance (V4L2 GREY, libcamera R8)
};
std::string_view RawFormatName(RawFormat format);

// Turns one frame into an image: CV_8UC3 BGR, or CV_8UC1 for kGrey.
// `bytes_per_line` 0 means tightly packed. Returns an empty Mat when the data
// is too short or (MJPEG) undecodable; the caller counts it incomplete.
cv::Mat DecodeFrame(RawFormat format, const void* data, std::size_t size, int width, int height,
                    int bytes_per_line = 0);

// ---- V4L2 ----------------------------------------------------------------

// FOURCC helpers: V4l2Fourcc('Y','U','Y','V'), V4l2FourccName(x) = "YUYV".
constexpr std::uint32_t V4l2Fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
}
std::string V4l2FourccName(std::uint32_t fourcc);
// The RawFormat a FOURCC decodes as, if supported (YUYV, MJPG, JPEG, BGR3, RGB3, GREY).
std::optional<RawFormat> RawFormatOfV4l2(std::uint32_t fourcc);

struct FrameSize {
  int width = 0;
  int height = 0;
  bool operator==(const FrameSize&) const = default;
};

// One VIDIOC_ENUM_FMT entry with its VIDIOC_ENUM_FRAMESIZES answer.
struct V4l2FormatDescription {
  std::uint32_t fourcc = 0;
  std::vector<FrameSize> sizes;  // discrete sizes; empty when stepwise
  // Stepwise/continuous sizes (used when `sizes` is empty and max_width > 0).
  int min_width = 0, max_width = 0, step_width = 1;
  int min_height = 0, max_height = 0, step_height = 1;
};

struct V4l2Choice {
  std::uint32_t fourcc = 0;
  RawFormat raw = RawFormat::kYuyv;
  FrameSize size;
};

// Picks the format to ask for: YUYV first, then MJPEG, then BGR3/RGB3/GREY;
// the requested size when the format offers it, otherwise the nearest offered
// size (Adjusted, saying so); with no request, the largest size. Nothing
// decodable: nullopt and `result` Invalid listing what the device offers.
std::optional<V4l2Choice> NegotiateV4l2Format(const std::vector<V4l2FormatDescription>& formats,
                                              std::optional<FrameSize> requested,
                                              SettingsResult* result);
// What VIDIOC_S_FMT returned against what was asked: another size is
// Adjusted, another (undecodable) pixel format Invalid. Returns the format
// to stream (nullopt when Invalid).
std::optional<V4l2Choice> CheckV4l2Reply(const V4l2Choice& asked, std::uint32_t reply_fourcc,
                                         FrameSize reply_size, SettingsResult* result);
// Frame-rate negotiation over the frame intervals the device offers for the
// chosen size (as rates in fps): the nearest one; Adjusted when it differs
// from `requested` by more than 1 %. Empty `offered`: `requested` as is.
double NegotiateFrameRate(const std::vector<double>& offered, double requested,
                          SettingsResult* result);

// ---- libcamera -------------------------------------------------------------

// The RawFormat of a libcamera pixel format name ("YUYV", "MJPEG", "RGB888",
// "BGR888", "XRGB8888", "R8"), if supported.
std::optional<RawFormat> RawFormatOfLibcamera(std::string_view name);
// Picks a stream pixel format from what the stream offers: RGB888, BGR888,
// XRGB8888, YUYV, MJPEG, R8 in that order. None: nullopt, `result` Invalid.
std::optional<std::string> NegotiateLibcameraFormat(const std::vector<std::string>& offered,
                                                    SettingsResult* result);
// After CameraConfiguration::validate(): records an Adjusted message when the
// validated size or format differ from what was asked.
void CheckLibcameraValidation(const std::string& asked_format, std::optional<FrameSize> asked_size,
                              const std::string& validated_format, FrameSize validated_size,
                              SettingsResult* result);

// ---- Aravis ------------------------------------------------------------------

// The OpenCV cvtColor code that turns a GenICam Bayer 8-bit mosaic
// ("BayerRG8", "BayerBG8", "BayerGR8", "BayerGB8") into BGR, or nullopt for
// anything else. GenICam names the first row; OpenCV the second row's
// second and third pixels, so BayerBG8 (BGGR) is COLOR_BayerRG2BGR.
std::optional<int> BayerToBgrCode(std::string_view genicam_format);

// Exponential back-off: initial * 2^attempt, capped at max_s.
double BackoffDelay(int attempt, double initial_s, double max_s);

}  // namespace scanimate::acquisition
