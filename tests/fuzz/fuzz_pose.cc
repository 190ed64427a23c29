// libFuzzer target: DecodePose on arbitrary frames (fuzz_frames.h).
#include <cmath>

#include "fuzz_frames.h"
#include "scanimate/net/wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate::net;
  WireView view;
  view.topic = kPoseTopic;
  view.frames = fuzz::SplitFrames(data, size);
  DecodeError error;
  const auto decoded = DecodePose(view, &error);
  if (!decoded) {
    if (error.message.empty()) __builtin_trap();
    return 0;
  }
  if (decoded->parameters.size() != static_cast<std::size_t>(kNumPoseParameters)) __builtin_trap();
  if (!decoded->vertices.allFinite()) __builtin_trap();
  if (view.frames[1].size() != static_cast<std::size_t>(decoded->vertices.size()) * 4)
    __builtin_trap();
  return 0;
}
