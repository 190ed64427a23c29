// libFuzzer target: ReadCorrespondences (retarget's loader) on arbitrary JSON.
#include "fuzz_file.h"
#include "scanimate/retarget/correspondences.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  using namespace scanimate::retarget;
  const std::filesystem::path file = fuzz::ScratchFolder() / "correspondences.json";
  fuzz::WriteFile(file, {reinterpret_cast<const char*>(data), size});
  fuzz::ExpectOnlyInputErrors([&] {
    const Correspondences c = ReadCorrespondences(file);
    for (const CorrespondencePair& pair : c.pairs) {
      if (pair.template_triangle < 0 || pair.target_triangle < 0) __builtin_trap();
    }
  });
  return 0;
}
