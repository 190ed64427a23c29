#pragma once
// The daemons' configs of a live run (docs/acquire.md, docs/track.md,
// docs/retargetd.md), written as the files an operator would write, so that
// the daemons read them exactly as under systemd.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace scanimate::live::internal {

std::string LoopbackEndpoint(int port);  // "tcp://127.0.0.1:PORT"

// A YAML double-quoted scalar of `text` (paths with spaces, colons, quotes).
std::string YamlQuoted(const std::string& text);

// The session as a replay:// URI's target (percent-encoded where the URI
// syntax needs it).
std::string ReplayUri(const std::filesystem::path& session, int camera, std::int64_t epoch_ns);

struct AcquireHost {
  std::string host;  // "capture-0"
  int publish_port = 0;
  int control_port = 0;
  std::vector<int> cameras;  // session camera indices = rig indices
};

std::string AcquireConfigText(const AcquireHost& host, const std::filesystem::path& session,
                              const std::vector<std::string>& camera_names, std::int64_t epoch_ns);

struct TrackerPorts {
  std::vector<int> subscribe;  // the acquire daemons' publish ports
  int publish_port = 0;
  int control_port = 0;
};
// state_file: where the tracker keeps its recent poses for a restart.
std::string TrackConfigText(const TrackerPorts& ports, const std::filesystem::path& calibration,
                            const std::filesystem::path& shape, double fps, int threads,
                            double budget_ms, bool skip_when_behind,
                            const std::filesystem::path& state_file);

struct RetargetInputs {
  int subscribe_port = 0;  // the tracker's publish port
  int publish_port = 0;
  int control_port = 0;
  std::filesystem::path template_reference, target, correspondences;
  int threads = 0;
  bool skip_when_behind = true;
  // The retarget core's set-up cache: a restarted daemon reads it.
  std::filesystem::path setup_cache;
};
std::string RetargetConfigText(const RetargetInputs& inputs);

// Writes `text` to `file` (through a temporary file renamed into place).
void WriteTextFile(const std::filesystem::path& file, const std::string& text);

}  // namespace scanimate::live::internal
