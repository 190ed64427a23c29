// The live runner's daemon processes: what environment they start with.
#include <stdlib.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "../../live/src/daemon_process.h"
#include "testing/temp_folder.h"

namespace scanimate::live::internal {
namespace {

using test_support::TempFolder;

// The OMP_WAIT_POLICY a daemon started now sees.
std::string WaitPolicySeen(const TempFolder& temp) {
  const std::filesystem::path out = temp / "policy.txt";
  DaemonProcess process(
      "probe", {"/bin/sh", "-c", "printf '%s' \"$OMP_WAIT_POLICY\" > '" + out.string() + "'"},
      temp / "probe.log");
  process.Start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (process.Running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(process.Stop(std::chrono::seconds(1)), 0);
  std::ifstream in(out);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(DaemonProcessTest, DaemonsWaitPassivelyUnlessTheUserSaysOtherwise) {
  TempFolder temp("daemon_process");
  const char* before = getenv("OMP_WAIT_POLICY");
  const std::string saved = before ? before : "";
  unsetenv("OMP_WAIT_POLICY");
  EXPECT_EQ(WaitPolicySeen(temp), "PASSIVE");
  setenv("OMP_WAIT_POLICY", "ACTIVE", 1);
  EXPECT_EQ(WaitPolicySeen(temp), "ACTIVE");
  if (before) {
    setenv("OMP_WAIT_POLICY", saved.c_str(), 1);
  } else {
    unsetenv("OMP_WAIT_POLICY");
  }
}

}  // namespace
}  // namespace scanimate::live::internal
