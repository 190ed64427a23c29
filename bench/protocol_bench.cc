// Wire-protocol benchmark: the two mask encodings (RLE, PNG) on body masks,
// size and encode/decode time, and whole silhouette messages. Masks come from
// a folder of PNG masks (--masks DIR, searched recursively: e.g. a simulated
// session's groundtruth/masks) or, by default, synthetic walking-body
// silhouettes at 640x480. Prints figures and, as the last line, one JSON
// object. Never fails on time.
//
//   bench_protocol [--quick] [--masks DIR] [--frames N] [--width W --height H]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "bench_cli.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/net/wire.h"

namespace scanimate::net {
namespace {

using Clock = std::chrono::steady_clock;

// A person seen from the side-ish while walking: torso, head, swinging arms
// and legs (thick polylines), with a ragged edge like a real extraction.
cv::Mat WalkingBody(int width, int height, int frame) {
  cv::Mat mask(height, width, CV_8UC1, cv::Scalar(0));
  const double s = height / 480.0, phase = 0.35 * frame;
  const cv::Point hip(width / 2 + static_cast<int>(40 * s * std::sin(0.05 * frame)),
                      static_cast<int>(260 * s));
  const cv::Point neck = hip + cv::Point(0, static_cast<int>(-130 * s));
  auto limb = [&](cv::Point from, double angle, double length, int thickness) {
    const cv::Point to = from + cv::Point(static_cast<int>(length * s * std::sin(angle)),
                                          static_cast<int>(length * s * std::cos(angle)));
    cv::line(mask, from, to, cv::Scalar(255), std::max(1, static_cast<int>(thickness * s)));
    return to;
  };
  cv::ellipse(mask, (hip + neck) / 2, cv::Size(static_cast<int>(32 * s), static_cast<int>(72 * s)),
              0, 0, 360, cv::Scalar(255), -1);
  cv::circle(mask, neck + cv::Point(0, static_cast<int>(-28 * s)), static_cast<int>(20 * s),
             cv::Scalar(255), -1);
  for (int side : {-1, 1}) {
    const double swing = side * 0.45 * std::sin(phase);
    limb(limb(neck + cv::Point(side * static_cast<int>(26 * s), 8), swing, 70, 18), swing * 1.4, 65,
         14);
    const cv::Point knee =
        limb(hip + cv::Point(side * static_cast<int>(14 * s), 0), -swing, 95, 26);
    limb(knee, -swing + 0.3 * std::max(0.0, side * std::sin(phase)), 95, 20);
  }
  // Ragged edge: per-frame noise on the boundary, as from background subtraction.
  cv::Mat noise(height, width, CV_8UC1);
  cv::randu(noise, 0, 256);
  cv::Mat edge;
  cv::morphologyEx(mask, edge, cv::MORPH_GRADIENT, cv::Mat());
  mask.setTo(0, (edge > 0) & (noise < 64));
  return mask;
}

std::vector<cv::Mat> LoadMasks(const std::filesystem::path& folder, int limit) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(folder))
    if (entry.is_regular_file() && entry.path().extension() == ".png")
      files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  std::vector<cv::Mat> masks;
  for (const auto& file : files) {
    if (static_cast<int>(masks.size()) >= limit) break;
    cv::Mat mask = ReadImageFile(file, ImageColour::kGrey);
    if (!mask.empty()) masks.push_back(mask > 0);
  }
  if (masks.empty()) throw std::invalid_argument("no PNG masks under " + folder.string());
  return masks;
}

template <class F>
double MicrosecondsPer(int repeats, F&& f) {
  const auto start = Clock::now();
  for (int r = 0; r < repeats; ++r) f();
  return std::chrono::duration<double, std::micro>(Clock::now() - start).count() / repeats;
}

struct BenchOptions {
  int frames = 64;
  int width = 640;
  int height = 480;
  int repeats = 5;
  std::string masks_folder;  // empty: synthetic masks
};

int Run(const BenchOptions& o) {
  const int frames = o.frames, width = o.width, height = o.height, repeats = o.repeats;
  const std::string& masks_folder = o.masks_folder;
  std::vector<cv::Mat> masks;
  if (masks_folder.empty()) {
    for (int k = 0; k < frames; ++k) masks.push_back(WalkingBody(width, height, k));
  } else {
    masks = LoadMasks(masks_folder, frames);
  }
  const std::string source = masks_folder.empty() ? "synthetic" : "files";
  double foreground = 0;
  for (const cv::Mat& m : masks) foreground += cv::countNonZero(m) / double(m.total());
  std::printf("%zu %s masks of %dx%d, %.1f%% foreground on average\n", masks.size(), source.c_str(),
              masks[0].cols, masks[0].rows, 100.0 * foreground / masks.size());

  struct Figures {
    double bytes = 0, encode_us = 0, decode_us = 0;
  } rle, png;
  double message_us = 0;
  for (const cv::Mat& mask : masks) {
    Bytes r, p;
    rle.encode_us += MicrosecondsPer(repeats, [&] { r = EncodeMaskRle(mask); });
    png.encode_us += MicrosecondsPer(repeats, [&] { p = EncodeMaskPng(mask); });
    cv::Mat out;
    rle.decode_us += MicrosecondsPer(repeats, [&] {
      if (!DecodeMaskRle(r, mask.cols, mask.rows, &out, nullptr)) throw std::logic_error("rle");
    });
    if (cv::countNonZero(out != mask) != 0) throw std::logic_error("RLE round trip differs");
    png.decode_us += MicrosecondsPer(repeats, [&] {
      if (!DecodeMaskPng(p, mask.cols, mask.rows, &out, nullptr)) throw std::logic_error("png");
    });
    if (cv::countNonZero(out != mask) != 0) throw std::logic_error("PNG round trip differs");
    rle.bytes += r.size();
    png.bytes += p.size();
    SilhouetteMessage message;
    message.camera_name = "cam0";
    message.mask = mask;
    message_us += MicrosecondsPer(repeats, [&] {
      const WireMessage wire = EncodeSilhouette(message);
      if (!DecodeSilhouette(View(wire))) throw std::logic_error("message");
    });
  }
  const double n = static_cast<double>(masks.size());
  for (Figures* f : {&rle, &png}) {
    f->bytes /= n;
    f->encode_us /= n;
    f->decode_us /= n;
  }
  message_us /= n;
  const double raw = static_cast<double>(masks[0].total());
  std::printf("rle: %8.0f bytes (%5.2f%% of raw), encode %7.1f us, decode %7.1f us\n", rle.bytes,
              100 * rle.bytes / raw, rle.encode_us, rle.decode_us);
  std::printf("png: %8.0f bytes (%5.2f%% of raw), encode %7.1f us, decode %7.1f us\n", png.bytes,
              100 * png.bytes / raw, png.encode_us, png.decode_us);
  std::printf("silhouette message (default %s), encode + decode: %.1f us\n",
              std::string(ToString(kDefaultMaskEncoding)).c_str(), message_us);
  std::printf(
      "{\"masks\": %zu, \"source\": \"%s\", \"width\": %d, \"height\": %d, \"rle_bytes\": %.0f, "
      "\"png_bytes\": %.0f, \"rle_encode_us\": %.1f, \"rle_decode_us\": %.1f, "
      "\"png_encode_us\": %.1f, \"png_decode_us\": %.1f, \"message_us\": %.1f}\n",
      masks.size(), source.c_str(), masks[0].cols, masks[0].rows, rle.bytes, png.bytes,
      rle.encode_us, rle.decode_us, png.encode_us, png.decode_us, message_us);
  return 0;
}

}  // namespace
}  // namespace scanimate::net

int main(int argc, char** argv) {
  using namespace scanimate::bench;
  scanimate::net::BenchOptions o;
  bool quick = false;
  CLI::App cli("Mask encodings (RLE vs PNG) and silhouette messages", "bench_protocol");
  cli.add_flag("--quick", quick, "8 masks, one repeat (the smoke test)");
  cli.add_option("--masks", o.masks_folder, "Folder of mask PNG files instead of synthetic masks");
  cli.add_option("--frames", o.frames, "Masks")->check(BoundedCount(1, 100000));
  cli.add_option("--width", o.width, "Synthetic mask width")->check(BoundedCount(16, 8192));
  cli.add_option("--height", o.height, "Synthetic mask height")->check(BoundedCount(16, 8192));
  return ParseAndRun(cli, argc, argv, [&] {
    if (quick) {
      o.frames = 8;
      o.repeats = 1;
    }
    return scanimate::net::Run(o);
  });
}
