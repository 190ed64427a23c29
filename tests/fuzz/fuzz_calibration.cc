// libFuzzer target: ReadCalibration on an arbitrary calibration.yaml.
#include "fuzz_file.h"
#include "scanimate/core/camera.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  const std::filesystem::path file = fuzz::ScratchFolder() / "calibration.yaml";
  fuzz::WriteFile(file, {reinterpret_cast<const char*>(data), size});
  fuzz::ExpectOnlyInputErrors([&] {
    const Calibration calibration = ReadCalibration(file);
    for (const Camera& camera : calibration.cameras) {
      if (camera.intrinsics.width <= 0 || camera.intrinsics.height <= 0) __builtin_trap();
    }
  });
  return 0;
}
