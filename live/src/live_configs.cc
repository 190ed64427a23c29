#include "live_configs.h"

#include <cstdio>
#include <fstream>

#include "scanimate/core/error.h"

namespace scanimate::live::internal {
namespace fs = std::filesystem;

std::string LoopbackEndpoint(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

std::string YamlQuoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string ReplayUri(const fs::path& session, int camera, std::int64_t epoch_ns) {
  std::string target;
  for (const unsigned char c : fs::absolute(session).lexically_normal().string()) {
    // What a URI's path may hold as it is; everything else as %XX.
    if (std::isalnum(c) ||
        std::string_view("/-._~").find(static_cast<char>(c)) != std::string_view::npos) {
      target += static_cast<char>(c);
    } else {
      char escaped[4];
      std::snprintf(escaped, sizeof(escaped), "%%%02X", c);
      target += escaped;
    }
  }
  return "replay://" + target + "?camera=" + std::to_string(camera) +
         "&epoch=" + std::to_string(epoch_ns);
}

std::string AcquireConfigText(const AcquireHost& host, const fs::path& session,
                              const std::vector<std::string>& camera_names, std::int64_t epoch_ns) {
  const fs::path folder = fs::absolute(session).lexically_normal();
  std::string text = "# Written by scanimate live: one capture host of the replayed rig.\n";
  text += "host: " + host.host + "\n";
  text += "publish: " + LoopbackEndpoint(host.publish_port) + "\n";
  text += "control: " + LoopbackEndpoint(host.control_port) + "\n";
  text += "security:\n  mode: none\n";
  text += "cameras:\n";
  for (const int camera : host.cameras) {
    const std::string& name = camera_names.at(static_cast<std::size_t>(camera));
    text += "  - name: " + YamlQuoted(name) + "\n";
    text += "    uri: " + YamlQuoted(ReplayUri(folder, camera, epoch_ns)) + "\n";
    text += "    rig_index: " + std::to_string(camera) + "\n";
    text +=
        "    background: " + YamlQuoted((folder / "background" / (name + ".png")).string()) + "\n";
  }
  return text;
}

std::string TrackConfigText(const TrackerPorts& ports, const fs::path& calibration,
                            const fs::path& shape, double fps, int threads, double budget_ms,
                            bool skip_when_behind, const fs::path& state_file) {
  std::string text = "# Written by scanimate live: the tracker daemon of the run.\n";
  text += "subscribe:\n";
  for (const int port : ports.subscribe) text += "  - " + LoopbackEndpoint(port) + "\n";
  text += "publish: " + LoopbackEndpoint(ports.publish_port) + "\n";
  text += "control: " + LoopbackEndpoint(ports.control_port) + "\n";
  text += "security:\n  mode: none\n";
  text += "calibration: " + YamlQuoted(fs::absolute(calibration).string()) + "\n";
  text += "shape: " + YamlQuoted(fs::absolute(shape).string()) + "\n";
  text += std::string("skip_when_behind: ") + (skip_when_behind ? "true" : "false") + "\n";
  text += "state_file: " + YamlQuoted(fs::absolute(state_file).string()) + "\n";
  char rate[64];
  std::snprintf(rate, sizeof(rate), "%.17g", fps);
  text += std::string("sync:\n  fps: ") + rate + "\n";
  text += "tracker:\n  threads: " + std::to_string(threads) + "\n";
  std::snprintf(rate, sizeof(rate), "%.17g", budget_ms);
  text += std::string("  frame_budget_ms: ") + rate + "\n";
  return text;
}

std::string RetargetConfigText(const RetargetInputs& inputs) {
  std::string text = "# Written by scanimate live: the retarget daemon of the run.\n";
  text += "subscribe: " + LoopbackEndpoint(inputs.subscribe_port) + "\n";
  text += "publish: " + LoopbackEndpoint(inputs.publish_port) + "\n";
  text += "control: " + LoopbackEndpoint(inputs.control_port) + "\n";
  text += "security:\n  mode: none\n";
  text +=
      "template_reference: " + YamlQuoted(fs::absolute(inputs.template_reference).string()) + "\n";
  text += "target: " + YamlQuoted(fs::absolute(inputs.target).string()) + "\n";
  text += "correspondences: " + YamlQuoted(fs::absolute(inputs.correspondences).string()) + "\n";
  text += std::string("skip_when_behind: ") + (inputs.skip_when_behind ? "true" : "false") + "\n";
  text += "retarget:\n  threads: " + std::to_string(inputs.threads) + "\n";
  if (!inputs.setup_cache.empty())
    text += "  setup_cache: " + YamlQuoted(fs::absolute(inputs.setup_cache).string()) + "\n";
  return text;
}

void WriteTextFile(const fs::path& file, const std::string& text) {
  const fs::path temporary = file.string() + ".partial";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw InputError(temporary.string() + ": cannot write");
  }
  fs::rename(temporary, file);
}

}  // namespace scanimate::live::internal
