// libFuzzer target: ReadAcquireConfig on an arbitrary acquire.yaml. The
// config only: nothing is opened or bound (the daemon's code is compiled in
// but dropped by the linker, see CMakeLists.txt).
#include "fuzz_file.h"
#include "scanimate/acquisition/acquire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  const std::filesystem::path file = fuzz::ScratchFolder() / "acquire.yaml";
  fuzz::WriteFile(file, {reinterpret_cast<const char*>(data), size});
  fuzz::ExpectOnlyInputErrors([&] {
    const acquisition::AcquireConfig config = acquisition::ReadAcquireConfig(file);
    if (config.cameras.empty() || !(config.watchdog_interval_s > 0)) __builtin_trap();
  });
  return 0;
}
