#include "scanimate/core/image_codec.h"

#include <spng.h>
#include <turbojpeg.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>

#include <opencv2/imgproc.hpp>

#include "scanimate/core/error.h"

namespace scanimate {
namespace fs = std::filesystem;
namespace {

constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

// An empty image, the reason in `why`.
cv::Mat Failed(std::string* why, const std::string& text) {
  if (why) *why = text;
  return {};
}

void CheckEncodable(const cv::Mat& image, const char* codec) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw InputError(std::string(codec) + ": can only encode 8-bit grey or BGR images, not type " +
                     std::to_string(image.type()) + (image.empty() ? " (empty)" : ""));
}

struct SpngFree {
  void operator()(spng_ctx* ctx) const { spng_ctx_free(ctx); }
};
using SpngContext = std::unique_ptr<spng_ctx, SpngFree>;

struct TurboFree {
  void operator()(void* handle) const { tjDestroy(handle); }
};
using TurboHandle = std::unique_ptr<void, TurboFree>;

cv::Mat ToColour(cv::Mat image, int from_channels, ImageColour colour) {
  if (colour == ImageColour::kGrey && from_channels == 3) {
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }
  if (colour == ImageColour::kBgr && from_channels == 1) {
    cv::Mat bgr;
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
  }
  return image;
}

cv::Mat DecodePng(std::span<const std::uint8_t> bytes, ImageColour colour, std::string* why,
                  int max_side) {
  SpngContext ctx(spng_ctx_new(0));
  if (!ctx) return Failed(why, "PNG: out of memory");
  spng_set_image_limits(ctx.get(), max_side, max_side);
  spng_set_chunk_limits(ctx.get(), 64u << 20, 64u << 20);
  int err = spng_set_png_buffer(ctx.get(), bytes.data(), bytes.size());
  spng_ihdr ihdr{};
  if (!err) err = spng_get_ihdr(ctx.get(), &ihdr);
  if (err) return Failed(why, std::string("PNG: ") + spng_strerror(err));
  // Grey of 8 bits or fewer decodes as grey; everything else through RGB
  // (palette, alpha, 16 bits all convert), then to what was asked.
  const bool grey = ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE && ihdr.bit_depth <= 8;
  const int format = grey ? SPNG_FMT_G8 : SPNG_FMT_RGB8;
  std::size_t size = 0;
  err = spng_decoded_image_size(ctx.get(), format, &size);
  if (err) return Failed(why, std::string("PNG: ") + spng_strerror(err));
  cv::Mat image(static_cast<int>(ihdr.height), static_cast<int>(ihdr.width),
                grey ? CV_8UC1 : CV_8UC3);
  if (size != image.total() * image.elemSize()) return Failed(why, "PNG: unexpected decoded size");
  err = spng_decode_image(ctx.get(), image.data, size, format, 0);
  if (err) return Failed(why, std::string("PNG: ") + spng_strerror(err));
  if (!grey) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return ToColour(image, grey ? 1 : 3, colour);
}

cv::Mat DecodeJpeg(std::span<const std::uint8_t> bytes, ImageColour colour, std::string* why,
                   int max_side) {
  TurboHandle handle(tjInitDecompress());
  if (!handle) return Failed(why, "JPEG: cannot start the decoder");
  int width = 0, height = 0, subsampling = 0, colourspace = 0;
  auto* data = const_cast<unsigned char*>(bytes.data());
  const auto size = static_cast<unsigned long>(bytes.size());
  if (tjDecompressHeader3(handle.get(), data, size, &width, &height, &subsampling, &colourspace) !=
      0)
    return Failed(why, std::string("JPEG: ") + tjGetErrorStr2(handle.get()));
  if (width <= 0 || height <= 0 || width > max_side || height > max_side)
    return Failed(why, "JPEG: " + std::to_string(width) + "x" + std::to_string(height) +
                           " is over the limit of " + std::to_string(max_side) + " a side");
  const bool grey = colour == ImageColour::kGrey;
  cv::Mat image(height, width, grey ? CV_8UC1 : CV_8UC3);
  if (tjDecompress2(handle.get(), data, size, image.data, width, static_cast<int>(image.step),
                    height, grey ? TJPF_GRAY : TJPF_BGR, 0) != 0 &&
      tjGetErrorCode(handle.get()) == TJERR_FATAL)
    return Failed(why, std::string("JPEG: ") + tjGetErrorStr2(handle.get()));
  return image;
}

}  // namespace

std::vector<std::uint8_t> EncodePng(const cv::Mat& image, int level) {
  CheckEncodable(image, "PNG");
  if (level < 0 || level > 9) throw InputError("PNG: level " + std::to_string(level) + " not 0..9");
  // PNG holds RGB, in contiguous rows. (A fresh Mat for the conversion: one
  // sharing the caller's pixels would be converted in place.)
  cv::Mat rows;
  if (image.channels() == 3) {
    cv::cvtColor(image, rows, cv::COLOR_BGR2RGB);
  } else {
    rows = image.isContinuous() ? image : image.clone();
  }
  SpngContext ctx(spng_ctx_new(SPNG_CTX_ENCODER));
  if (!ctx) throw std::runtime_error("PNG: out of memory");
  spng_set_option(ctx.get(), SPNG_ENCODE_TO_BUFFER, 1);
  spng_set_option(ctx.get(), SPNG_IMG_COMPRESSION_LEVEL, level);
  spng_ihdr ihdr{};
  ihdr.width = static_cast<std::uint32_t>(image.cols);
  ihdr.height = static_cast<std::uint32_t>(image.rows);
  ihdr.bit_depth = 8;
  ihdr.color_type = image.channels() == 3 ? SPNG_COLOR_TYPE_TRUECOLOR : SPNG_COLOR_TYPE_GRAYSCALE;
  int err = spng_set_ihdr(ctx.get(), &ihdr);
  if (!err)
    err = spng_encode_image(ctx.get(), rows.data, rows.total() * rows.elemSize(), SPNG_FMT_PNG,
                            SPNG_ENCODE_FINALIZE);
  if (err) throw std::runtime_error(std::string("PNG encoding failed: ") + spng_strerror(err));
  std::size_t length = 0;
  void* png = spng_get_png_buffer(ctx.get(), &length, &err);
  if (!png) throw std::runtime_error(std::string("PNG encoding failed: ") + spng_strerror(err));
  const auto* begin = static_cast<const std::uint8_t*>(png);
  std::vector<std::uint8_t> bytes(begin, begin + length);
  std::free(png);
  return bytes;
}

std::vector<std::uint8_t> EncodeJpeg(const cv::Mat& image, int quality) {
  CheckEncodable(image, "JPEG");
  if (quality < 1 || quality > 100)
    throw InputError("JPEG: quality " + std::to_string(quality) + " not 1..100");
  TurboHandle handle(tjInitCompress());
  if (!handle) throw std::runtime_error("JPEG: cannot start the encoder");
  const bool grey = image.channels() == 1;
  unsigned char* jpeg = nullptr;
  unsigned long length = 0;
  if (tjCompress2(handle.get(), image.data, image.cols, static_cast<int>(image.step), image.rows,
                  grey ? TJPF_GRAY : TJPF_BGR, &jpeg, &length, grey ? TJSAMP_GRAY : TJSAMP_420,
                  quality, 0) != 0) {
    const std::string error = tjGetErrorStr2(handle.get());
    tjFree(jpeg);
    throw std::runtime_error("JPEG encoding failed: " + error);
  }
  std::vector<std::uint8_t> bytes(jpeg, jpeg + length);
  tjFree(jpeg);
  return bytes;
}

cv::Mat DecodeImageBytes(std::span<const std::uint8_t> bytes, ImageColour colour, std::string* why,
                         int max_side) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngSignature, 8) == 0)
    return DecodePng(bytes, colour, why, max_side);
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF)
    return DecodeJpeg(bytes, colour, why, max_side);
  return Failed(why, bytes.empty() ? "empty" : "neither PNG nor JPEG (no signature of either)");
}

cv::Mat ReadImageFile(const fs::path& file, ImageColour colour, std::string* why) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return Failed(why, "cannot be opened");
  // One read of the whole file (version 1 sessions replay through here).
  const std::streamoff size = in.tellg();
  if (size < 0) return Failed(why, "read error");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), size)) return Failed(why, "read error");
  return DecodeImageBytes(bytes, colour, why);
}

void WriteImageFile(const fs::path& file, const cv::Mat& image) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  std::vector<std::uint8_t> bytes;
  if (extension == ".png") {
    bytes = EncodePng(image);
  } else if (extension == ".jpg" || extension == ".jpeg") {
    bytes = EncodeJpeg(image, 95);
  } else {
    throw InputError(file.string() + ": an image file must end in .png, .jpg or .jpeg");
  }
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw InputError(file.string() + ": cannot be written");
}

}  // namespace scanimate
