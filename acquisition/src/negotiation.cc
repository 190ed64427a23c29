#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/image_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <opencv2/imgproc.hpp>

namespace scanimate::acquisition {
namespace {

std::string SizeText(FrameSize size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

// Offered sizes of one format (stepwise ranges contribute their corners
// and, when it fits, the requested size snapped to the steps).
std::vector<FrameSize> OfferedSizes(const V4l2FormatDescription& format,
                                    std::optional<FrameSize> requested) {
  if (!format.sizes.empty() || format.max_width <= 0) return format.sizes;
  std::vector<FrameSize> sizes = {{format.min_width, format.min_height},
                                  {format.max_width, format.max_height}};
  if (requested) {
    auto snap = [](int value, int low, int high, int step) {
      value = std::clamp(value, low, high);
      step = std::max(step, 1);
      return low + (value - low) / step * step;
    };
    sizes.push_back(
        {snap(requested->width, format.min_width, format.max_width, format.step_width),
         snap(requested->height, format.min_height, format.max_height, format.step_height)});
  }
  return sizes;
}

int FormatRank(RawFormat raw) {
  switch (raw) {
    case RawFormat::kYuyv:
      return 0;
    case RawFormat::kMjpeg:
      return 1;
    case RawFormat::kBgr24:
      return 2;
    case RawFormat::kRgb24:
      return 3;
    case RawFormat::kBgrx32:
      return 4;
    case RawFormat::kGrey:
      return 5;
  }
  return 9;
}

}  // namespace

std::string_view RawFormatName(RawFormat format) {
  switch (format) {
    case RawFormat::kYuyv:
      return "YUYV";
    case RawFormat::kMjpeg:
      return "MJPEG";
    case RawFormat::kBgr24:
      return "BGR24";
    case RawFormat::kRgb24:
      return "RGB24";
    case RawFormat::kBgrx32:
      return "BGRX32";
    case RawFormat::kGrey:
      return "GREY";
  }
  return "?";
}

cv::Mat DecodeFrame(RawFormat format, const void* data, std::size_t size, int width, int height,
                    int bytes_per_line) {
  if (data == nullptr || width <= 0 || height <= 0) return {};
  auto* bytes = static_cast<unsigned char*>(const_cast<void*>(data));
  if (format == RawFormat::kMjpeg) {
    if (size == 0) return {};
    const cv::Mat image =
        DecodeImageBytes(std::span<const std::uint8_t>(bytes, size), ImageColour::kBgr);
    if (image.empty() || image.cols != width || image.rows != height) return {};
    return image;
  }
  int channels = 0, type = 0;
  switch (format) {
    case RawFormat::kYuyv:
      channels = 2;
      type = CV_8UC2;
      break;
    case RawFormat::kBgr24:
    case RawFormat::kRgb24:
      channels = 3;
      type = CV_8UC3;
      break;
    case RawFormat::kBgrx32:
      channels = 4;
      type = CV_8UC4;
      break;
    case RawFormat::kGrey:
      channels = 1;
      type = CV_8UC1;
      break;
    case RawFormat::kMjpeg:
      break;
  }
  const std::size_t stride =
      bytes_per_line > 0 ? static_cast<std::size_t>(bytes_per_line)
                         : static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  if (stride < static_cast<std::size_t>(width) * channels ||
      size < stride * static_cast<std::size_t>(height - 1) +
                 static_cast<std::size_t>(width) * channels) {
    return {};
  }
  const cv::Mat wrapped(height, width, type, bytes, stride);
  cv::Mat out;
  switch (format) {
    case RawFormat::kYuyv:
      cv::cvtColor(wrapped, out, cv::COLOR_YUV2BGR_YUYV);
      break;
    case RawFormat::kBgr24:
      out = wrapped.clone();
      break;
    case RawFormat::kRgb24:
      cv::cvtColor(wrapped, out, cv::COLOR_RGB2BGR);
      break;
    case RawFormat::kBgrx32:
      cv::cvtColor(wrapped, out, cv::COLOR_BGRA2BGR);
      break;
    case RawFormat::kGrey:
      out = wrapped.clone();
      break;
    case RawFormat::kMjpeg:
      break;
  }
  return out;
}

std::string V4l2FourccName(std::uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    name += (c >= 32 && c < 127) ? c : '?';
  }
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return name;
}

std::optional<RawFormat> RawFormatOfV4l2(std::uint32_t fourcc) {
  if (fourcc == V4l2Fourcc('Y', 'U', 'Y', 'V')) return RawFormat::kYuyv;
  if (fourcc == V4l2Fourcc('M', 'J', 'P', 'G') || fourcc == V4l2Fourcc('J', 'P', 'E', 'G')) {
    return RawFormat::kMjpeg;
  }
  if (fourcc == V4l2Fourcc('B', 'G', 'R', '3')) return RawFormat::kBgr24;
  if (fourcc == V4l2Fourcc('R', 'G', 'B', '3')) return RawFormat::kRgb24;
  if (fourcc == V4l2Fourcc('G', 'R', 'E', 'Y')) return RawFormat::kGrey;
  return std::nullopt;
}

std::optional<V4l2Choice> NegotiateV4l2Format(const std::vector<V4l2FormatDescription>& formats,
                                              std::optional<FrameSize> requested,
                                              SettingsResult* result) {
  const V4l2FormatDescription* best = nullptr;
  RawFormat best_raw = RawFormat::kYuyv;
  // Among decodable formats: one offering the requested size exactly wins;
  // then the preference order.
  auto offers_exact = [&](const V4l2FormatDescription& f) {
    if (!requested) return true;
    const auto sizes = OfferedSizes(f, requested);
    return std::find(sizes.begin(), sizes.end(), *requested) != sizes.end();
  };
  for (const auto& format : formats) {
    const auto raw = RawFormatOfV4l2(format.fourcc);
    if (!raw || OfferedSizes(format, requested).empty()) continue;
    if (best == nullptr) {
      best = &format, best_raw = *raw;
      continue;
    }
    const bool exact = offers_exact(format), best_exact = offers_exact(*best);
    if ((exact && !best_exact) ||
        (exact == best_exact && FormatRank(*raw) < FormatRank(best_raw))) {
      best = &format, best_raw = *raw;
    }
  }
  if (best == nullptr) {
    std::string offered;
    for (const auto& format : formats) {
      offered += (offered.empty() ? "" : ", ") + V4l2FourccName(format.fourcc);
    }
    result->Refuse("no decodable pixel format (YUYV, MJPG, BGR3, RGB3, GREY); the device offers " +
                   (offered.empty() ? std::string("none") : offered));
    return std::nullopt;
  }
  const auto sizes = OfferedSizes(*best, requested);
  FrameSize chosen = sizes.front();
  if (requested) {
    double best_cost = std::numeric_limits<double>::max();
    for (const FrameSize& size : sizes) {
      const double cost = std::abs(double(size.width) * size.height -
                                   double(requested->width) * requested->height) +
                          std::abs(size.width - requested->width) +
                          std::abs(size.height - requested->height);
      if (cost < best_cost) best_cost = cost, chosen = size;
    }
    if (!(chosen == *requested)) {
      result->Adjust("frame size " + SizeText(*requested) + " is not offered in " +
                     V4l2FourccName(best->fourcc) + "; using " + SizeText(chosen));
    }
  } else {
    for (const FrameSize& size : sizes) {
      if (double(size.width) * size.height > double(chosen.width) * chosen.height) chosen = size;
    }
  }
  return V4l2Choice{best->fourcc, best_raw, chosen};
}

std::optional<V4l2Choice> CheckV4l2Reply(const V4l2Choice& asked, std::uint32_t reply_fourcc,
                                         FrameSize reply_size, SettingsResult* result) {
  const auto raw = RawFormatOfV4l2(reply_fourcc);
  if (!raw) {
    result->Refuse("asked for " + V4l2FourccName(asked.fourcc) + ", the driver set " +
                   V4l2FourccName(reply_fourcc) + ", which cannot be decoded");
    return std::nullopt;
  }
  if (reply_fourcc != asked.fourcc) {
    result->Adjust("asked for " + V4l2FourccName(asked.fourcc) + ", the driver chose " +
                   V4l2FourccName(reply_fourcc));
  }
  if (!(reply_size == asked.size)) {
    result->Adjust("asked for " + SizeText(asked.size) + ", the driver chose " +
                   SizeText(reply_size));
  }
  return V4l2Choice{reply_fourcc, *raw, reply_size};
}

double NegotiateFrameRate(const std::vector<double>& offered, double requested,
                          SettingsResult* result) {
  if (offered.empty()) return requested;
  double chosen = offered.front();
  for (double rate : offered) {
    if (std::abs(rate - requested) < std::abs(chosen - requested)) chosen = rate;
  }
  if (std::abs(chosen - requested) > 0.01 * requested) {
    std::ostringstream message;
    message << "frame rate " << requested << " fps is not offered; using " << chosen << " fps";
    result->Adjust(message.str());
  }
  return chosen;
}

std::optional<RawFormat> RawFormatOfLibcamera(std::string_view name) {
  // libcamera's names are DRM formats, little-endian words: RGB888 is stored
  // B, G, R in memory; BGR888 is R, G, B.
  if (name == "RGB888") return RawFormat::kBgr24;
  if (name == "BGR888") return RawFormat::kRgb24;
  if (name == "XRGB8888") return RawFormat::kBgrx32;
  if (name == "YUYV") return RawFormat::kYuyv;
  if (name == "MJPEG") return RawFormat::kMjpeg;
  if (name == "R8") return RawFormat::kGrey;
  return std::nullopt;
}

std::optional<std::string> NegotiateLibcameraFormat(const std::vector<std::string>& offered,
                                                    SettingsResult* result) {
  static const char* const kPreference[] = {"RGB888", "BGR888", "XRGB8888", "YUYV", "MJPEG", "R8"};
  for (const char* name : kPreference) {
    if (std::find(offered.begin(), offered.end(), name) != offered.end()) return std::string(name);
  }
  std::string list;
  for (const auto& name : offered) list += (list.empty() ? "" : ", ") + name;
  result->Refuse(
      "no decodable pixel format (RGB888, BGR888, XRGB8888, YUYV, MJPEG, R8); the "
      "stream offers " +
      (list.empty() ? std::string("none") : list));
  return std::nullopt;
}

void CheckLibcameraValidation(const std::string& asked_format, std::optional<FrameSize> asked_size,
                              const std::string& validated_format, FrameSize validated_size,
                              SettingsResult* result) {
  if (validated_format != asked_format) {
    result->Adjust("asked for " + asked_format + ", libcamera chose " + validated_format);
  }
  if (asked_size && !(validated_size == *asked_size)) {
    result->Adjust("asked for " + SizeText(*asked_size) + ", libcamera chose " +
                   SizeText(validated_size));
  }
}

std::optional<int> BayerToBgrCode(std::string_view genicam_format) {
  if (genicam_format == "BayerBG8") return cv::COLOR_BayerRG2BGR;
  if (genicam_format == "BayerRG8") return cv::COLOR_BayerBG2BGR;
  if (genicam_format == "BayerGR8") return cv::COLOR_BayerGB2BGR;
  if (genicam_format == "BayerGB8") return cv::COLOR_BayerGR2BGR;
  return std::nullopt;
}

double BackoffDelay(int attempt, double initial_s, double max_s) {
  double delay = initial_s;
  for (int i = 0; i < attempt && delay < max_s; ++i) delay *= 2;
  return std::min(delay, max_s);
}

}  // namespace scanimate::acquisition
