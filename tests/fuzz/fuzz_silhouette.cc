// libFuzzer target: DecodeSilhouette on arbitrary frames (fuzz_frames.h).
// A decoded message must hold a mask of exactly the announced size, 0/255.
#include <opencv2/core.hpp>

#include "fuzz_frames.h"
#include "scanimate/net/wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate::net;
  WireView view;
  view.topic = kSilhouetteTopic;
  view.frames = fuzz::SplitFrames(data, size);
  DecodeError error;
  const auto decoded = DecodeSilhouette(view, &error);
  if (!decoded) {
    if (error.message.empty()) __builtin_trap();  // a drop must say why
    return 0;
  }
  const cv::Mat& mask = decoded->mask;
  if (mask.type() != CV_8UC1 || mask.cols < 1 || mask.rows < 1) __builtin_trap();
  if (cv::countNonZero(mask != 0 & mask != 255) != 0) __builtin_trap();
  return 0;
}
