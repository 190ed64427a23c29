#include "tracker_state_file.h"

#include <chrono>
#include <cstring>

#include "scanimate/core/checked_file.h"

namespace scanimate::tracking {

namespace {

constexpr std::string_view kMagic = "scanimate tracker state\n";
constexpr std::uint32_t kVersion = 1;
// More poses than a tracker keeps (3) is a damaged file.
constexpr std::uint64_t kMaxPoses = 16;

template <typename T>
void Put(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof value);
}

}  // namespace

std::int64_t RealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void WriteTrackerStateFile(const std::filesystem::path& file, const TrackerState& state,
                           std::int64_t written_realtime_ns) {
  std::string out(kMagic);
  Put(&out, kVersion);
  Put(&out, written_realtime_ns);
  Put(&out, static_cast<std::uint64_t>(state.poses.size()));
  for (std::size_t k = 0; k < state.poses.size(); ++k) {
    Put(&out, state.frames[k]);
    out.append(reinterpret_cast<const char*>(state.poses[k].data()), sizeof(double) * kNumDofs);
  }
  Put(&out, state.recent_iou);
  WriteCheckedFile(file, out);
}

std::optional<TrackerState> ReadTrackerStateFile(const std::filesystem::path& file,
                                                 std::int64_t* written_realtime_ns,
                                                 std::string* why) {
  CheckedFileReader in(file);
  auto fail = [&](const std::string& reason) {
    *why = in.ok() ? reason : in.why();
    return std::nullopt;
  };
  std::string magic(kMagic.size(), '\0');
  if (!in.Read(magic.data(), magic.size()) || magic != kMagic) return fail("not a tracker state");
  std::uint32_t version = 0;
  if (!in.Read(&version, sizeof version)) return fail("");
  if (version != kVersion)
    return fail("version " + std::to_string(version) + ", this build reads " +
                std::to_string(kVersion));
  std::uint64_t count = 0;
  if (!in.Read(written_realtime_ns, sizeof *written_realtime_ns) || !in.Read(&count, sizeof count))
    return fail("");
  if (count > kMaxPoses) return fail("corrupt (" + std::to_string(count) + " poses)");
  TrackerState state;
  state.frames.resize(count);
  state.poses.resize(count);
  for (std::uint64_t k = 0; k < count; ++k) {
    if (!in.Read(&state.frames[k], sizeof state.frames[k]) ||
        !in.Read(state.poses[k].data(), sizeof(double) * kNumDofs))
      return fail("");
  }
  if (!in.Read(&state.recent_iou, sizeof state.recent_iou) || !in.AtEnd()) return fail("");
  return state;
}

}  // namespace scanimate::tracking
