// scanimate correspond: the correspondence page's server (correspond/server.h)
// until SIGINT or SIGTERM; `correspond suggest`: suggested correspondences
// for a scan (correspond/suggest.h). Its options: correspond_options.cc.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include <spdlog/spdlog.h>

#include "command_line.h"
#include "commands.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/correspond/server.h"
#include "scanimate/correspond/suggest.h"
#include "scanimate/correspond/template_files.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::app {

namespace {

// Set by SIGTERM/SIGINT (a handler may only set a flag).
volatile sig_atomic_t correspond_stop_signal = 0;
void RequestCorrespondStop(int signal_number) { correspond_stop_signal = signal_number; }

void RequireOption(const std::filesystem::path& value, const char* name, const char* command) {
  if (value.empty()) throw InputError(std::string(command) + ": " + name + " is required");
}

// The built page: beside an installed program (share/scanimate/web), else
// where this build tree wrote it.
std::filesystem::path DefaultWebRoot() {
  std::error_code error;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    const auto installed = exe.parent_path().parent_path() / "share/scanimate/web/correspond";
    if (std::filesystem::is_directory(installed)) return installed;
  }
#ifdef SCANIMATE_WEB_DIST_DIR
  return SCANIMATE_WEB_DIST_DIR;
#else
  return {};
#endif
}

int Suggest(const CorrespondCommandOptions& o) {
  const char* command = "correspond suggest";
  RequireOption(o.template_folder, "--template", command);
  RequireOption(o.scan, "--scan", command);
  CheckOutputLocation(o.out, "--out");
  const correspond::LabelledTemplate files =
      correspond::LoadTemplate(o.template_folder, "--template");
  const correspond::ArticulatedTemplate body(files.reference, files.labels,
                                             files.labels_file.string());
  const Mesh scan = ReadMesh(o.scan);
  retarget::Correspondences anchors;
  if (!o.anchors.empty()) anchors = retarget::ReadCorrespondences(o.anchors);
  correspond::SuggestOptions options;
  options.markers_per_segment = o.markers_per_segment;
  const correspond::Suggestion suggestion =
      correspond::SuggestCorrespondences(body, scan, anchors, options, o.out.string());
  for (const auto& note : suggestion.notes) spdlog::info("correspond suggest: {}", note);
  retarget::WriteCorrespondences(o.out, suggestion.correspondences);
  if (!o.posed_template.empty()) {
    WriteMesh(o.posed_template, {suggestion.posed_template, files.reference.F});
    spdlog::info("correspond suggest: the posed template written to {}", o.posed_template.string());
  }
  spdlog::info("correspond suggest: {} markers ({} unsure), {} fixed component(s) written to {}",
               suggestion.correspondences.pairs.size(), suggestion.unsure.size(),
               suggestion.correspondences.fixed_components.size(), o.out.string());
  return kExitOk;
}

int Serve(const CorrespondCommandOptions& o) {
  const char* command = "correspond";
  RequireOption(o.template_folder, "--template", command);
  RequireOption(o.scan, "--scan", command);
  RequireOption(o.correspondences, "--correspondences", command);
  const std::size_t colon = o.listen.rfind(':');
  int port = -1;
  if (colon != std::string::npos && colon > 0) {
    try {
      std::size_t used = 0;
      port = std::stoi(o.listen.substr(colon + 1), &used);
      if (used != o.listen.size() - colon - 1) port = -1;
    } catch (const std::exception&) {
      port = -1;
    }
  }
  if (port < 0 || port > 65535) {
    throw InputError("--listen: '" + o.listen + "' is not HOST:PORT (e.g. 127.0.0.1:8080)");
  }
  correspond::ServerOptions options;
  options.template_folder = o.template_folder;
  options.scan_file = o.scan;
  options.correspondences_file = o.correspondences;
  options.web_root = o.web_root.empty() ? DefaultWebRoot() : o.web_root;
  options.host = o.listen.substr(0, colon);
  options.port = port;
  if (o.correspondences.has_parent_path() &&
      !std::filesystem::is_directory(o.correspondences.parent_path())) {
    throw InputError("--correspondences: the folder of '" + o.correspondences.string() +
                     "' does not exist");
  }
  correspond::Server server(options);
  const int bound = server.Bind();
  if (options.host != "127.0.0.1" && options.host != "localhost" && options.host != "::1") {
    spdlog::warn(
        "correspond: listening on {}, not loopback: anyone who reaches this machine can "
        "read the scan and change the correspondences",
        options.host);
  }
  std::printf("correspond: serving http://%s:%d/ (template %s, scan %s, saving to %s)\n",
              options.host.c_str(), bound, o.template_folder.string().c_str(),
              o.scan.string().c_str(), o.correspondences.string().c_str());
  std::fflush(stdout);
  if (const std::string why = server.load_error(); !why.empty())
    spdlog::warn(
        "correspond: the page shows why the meshes did not read; fix the file and "
        "reload the page");
  // The handler only sets a flag (any thread may take the signal); a
  // watcher stops the server, and ends when the server stopped on its own.
  struct sigaction action {};
  action.sa_handler = RequestCorrespondStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  std::atomic<bool> served{false};
  std::thread stopper([&] {
    while (!served) {
      if (correspond_stop_signal != 0) {
        spdlog::info("correspond: signal {}: stopping", static_cast<int>(correspond_stop_signal));
        server.Stop();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  server.Run();
  served = true;
  stopper.join();
  return kExitOk;
}

}  // namespace

int RunCorrespond(const CorrespondCommandOptions& o) { return o.suggest ? Suggest(o) : Serve(o); }

}  // namespace scanimate::app
