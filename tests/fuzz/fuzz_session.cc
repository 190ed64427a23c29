// libFuzzer target: SessionReader on a session folder whose session.yaml is
// the input up to its first NUL byte, and cam0's timestamps.csv what follows
// it (docs/sessions.md). The frames themselves are not read.
#include "fuzz_file.h"
#include "scanimate/core/session.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanimate;
  const std::filesystem::path folder = fuzz::ScratchFolder() / "session";
  std::filesystem::create_directories(folder / "cam0");
  std::filesystem::create_directories(folder / "cam1");
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = input.find('\0');
  fuzz::WriteFile(folder / "session.yaml", input.substr(0, nul));
  fuzz::WriteFile(
      folder / "cam0/timestamps.csv",
      nul == std::string_view::npos
          ? std::string_view("frame_index,device_timestamp_ns,host_timestamp_ns\n0,0,0\n")
          : input.substr(nul + 1));
  fuzz::WriteFile(folder / "cam1/timestamps.csv",
                  "frame_index,device_timestamp_ns,host_timestamp_ns\n0,0,0\n");
  fuzz::ExpectOnlyInputErrors([&] { SessionReader reader(folder); });
  return 0;
}
