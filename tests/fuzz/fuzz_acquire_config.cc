// libFuzzer target: ReadAcquireConfig on an arbitrary acquire.yaml. Reading
// opens no camera, file or socket (paths and URIs are checked for their form
// only), so every input ends in a config or an InputError.
#include "fuzz_file.h"
#include "scanimate/acquisition/acquire_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  const std::filesystem::path file = fuzz::ScratchFolder() / "acquire.yaml";
  fuzz::WriteFile(file, {reinterpret_cast<const char*>(data), size});
  fuzz::ExpectOnlyInputErrors([&] {
    const acquisition::AcquireConfig config = acquisition::ReadAcquireConfig(file);
    // The reader's promises: at least one camera, each named, with a plate.
    if (config.cameras.empty()) __builtin_trap();
    for (const acquisition::AcquireCameraConfig& camera : config.cameras) {
      if (camera.name.empty() || camera.background.empty()) __builtin_trap();
    }
  });
  return 0;
}
