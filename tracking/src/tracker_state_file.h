#pragma once
// The tracker daemon's state_file (docs/track.md "Resuming"): a
// TrackerState and the CLOCK_REALTIME time it was written, as a core checked
// file (core/checked_file.h): a killed writer leaves the last whole file, a
// damaged one is refused.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {

// Throws InputError naming the file when it cannot be written.
void WriteTrackerStateFile(const std::filesystem::path& file, const TrackerState& state,
                           std::int64_t written_realtime_ns);

// The state and *written_realtime_ns, or nullopt with *why ("missing",
// "corrupt (...)", "not a tracker state", another version).
std::optional<TrackerState> ReadTrackerStateFile(const std::filesystem::path& file,
                                                 std::int64_t* written_realtime_ns,
                                                 std::string* why);

// CLOCK_REALTIME in nanoseconds (the file's times: comparable across
// processes and restarts).
std::int64_t RealtimeNs();

}  // namespace scanimate::tracking
