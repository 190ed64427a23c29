// libFuzzer target: DecodeMaskRle (input layout in fuzz_frames.h). The format
// is canonical, so whatever decodes must re-encode to the very same bytes.
#include <opencv2/core.hpp>

#include "fuzz_frames.h"
#include "scanimate/net/wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate::net;
  if (size < 4) return 0;
  const int width = 1 + (data[0] | (data[1] << 8)) % fuzz::kRleSideModulus;
  const int height = 1 + (data[2] | (data[3] << 8)) % fuzz::kRleSideModulus;
  const ByteView rle(data + 4, size - 4);
  cv::Mat mask;
  std::string why;
  if (!DecodeMaskRle(rle, width, height, &mask, &why)) {
    if (why.empty()) __builtin_trap();
    return 0;
  }
  if (mask.cols != width || mask.rows != height || mask.type() != CV_8UC1) __builtin_trap();
  const Bytes again = EncodeMaskRle(mask);
  if (again.size() != rle.size() || !std::equal(again.begin(), again.end(), rle.begin()))
    __builtin_trap();
  return 0;
}
