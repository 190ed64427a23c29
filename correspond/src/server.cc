#include "scanimate/correspond/server.h"

#include <cstring>
#include <fstream>
#include <mutex>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_check.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/correspond/articulated_template.h"
#include "scanimate/correspond/preview.h"
#include "scanimate/correspond/review.h"
#include "scanimate/correspond/suggest.h"
#include "scanimate/correspond/template_files.h"
#include "scanimate/tracking/skeleton.h"

// After Eigen: httplib brings <resolv.h>, whose `_res` macro breaks Eigen's
// headers when they come later.
#include <httplib.h>

namespace scanimate::correspond {

namespace {

using nlohmann::json;
using retarget::Correspondences;

constexpr const char* kJson = "application/json";
constexpr const char* kBinary = "application/octet-stream";

void Append(std::string* out, const void* data, std::size_t bytes) {
  out->append(static_cast<const char*>(data), bytes);
}
void AppendU32(std::string* out, std::uint32_t value) {
  Append(out, &value, 4);
}  // little-endian host

// "SCNM", n, m, float32 xyz per vertex, uint32 per triangle corner.
std::string MeshBytes(const Vertices& V, const Triangles& F) {
  std::string out = "SCNM";
  out.reserve(12 + 12 * V.rows() + 12 * F.rows());
  AppendU32(&out, static_cast<std::uint32_t>(V.rows()));
  AppendU32(&out, static_cast<std::uint32_t>(F.rows()));
  for (int v = 0; v < V.rows(); ++v)
    for (int d = 0; d < 3; ++d) {
      const float x = static_cast<float>(V(v, d));
      Append(&out, &x, 4);
    }
  for (int t = 0; t < F.rows(); ++t)
    for (int d = 0; d < 3; ++d) AppendU32(&out, static_cast<std::uint32_t>(F(t, d)));
  return out;
}

json ReviewJson(const Review& review) {
  json warnings = json::array();
  for (const auto& w : review.warnings) {
    warnings.push_back(
        {{"kind", WarningKindName(w.kind)},
         {"message", w.message},
         {"pair", w.pair ? json(*w.pair) : json(nullptr)},
         {"segment", w.segment ? json(tracking::BoneName(*w.segment)) : json(nullptr)},
         {"triangle", w.triangle ? json(*w.triangle) : json(nullptr)}});
  }
  return {{"ok", review.ok()}, {"errors", review.errors}, {"warnings", warnings}};
}

void Answer(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(), kJson);
}

}  // namespace

// The meshes the page works on, read from their files: immutable once
// read, shared by the request threads.
struct Inputs {
  LabelledTemplate template_files;
  std::unique_ptr<ArticulatedTemplate> body;
  Mesh scan;
  int scan_components = 0;
};

struct Server::Impl {
  ServerOptions options;
  // Read at start; while they fail every API request answers 422 with the
  // reason (the page shows it) and reads them again, so that a fixed file
  // is taken at the page's next reload.
  std::mutex inputs_mutex;
  std::shared_ptr<const Inputs> inputs;
  std::string load_error;
  std::mutex file_mutex;  // the correspondences file
  httplib::Server http;

  // Reads the inputs unless read; false (load_error says why) when they fail.
  bool Load() {
    std::lock_guard lock(inputs_mutex);
    if (inputs) return true;
    try {
      auto read = std::make_shared<Inputs>();
      read->template_files = LoadTemplate(options.template_folder, "--template");
      read->body = std::make_unique<ArticulatedTemplate>(read->template_files.reference,
                                                         read->template_files.labels,
                                                         read->template_files.labels_file.string());
      read->scan = ReadMesh(options.scan_file);
      if (read->scan.F.rows() == 0) throw InputError(options.scan_file.string() + ": no triangles");
      read->scan_components = CheckMesh(read->scan).num_components;
      inputs = std::move(read);
      if (!load_error.empty()) spdlog::info("correspond: the meshes read now");
      load_error.clear();
      return true;
    } catch (const InputError& e) {
      if (load_error != e.what()) spdlog::error("correspond: {}", e.what());
      load_error = e.what();
      return false;
    }
  }

  // The inputs for a request, or nullptr with the 422 answer given.
  std::shared_ptr<const Inputs> Ready(httplib::Response& res) {
    if (Load()) return inputs;
    Answer(res, 422, {{"error", load_error}});
    return nullptr;
  }

  // The request body as correspondences; InputError names "the request".
  Correspondences Parse(const httplib::Request& req) const {
    return retarget::ParseCorrespondences(req.body, "the page's correspondences");
  }

  void Routes();
};

Server::Server(const ServerOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.options = options;
  s.Load();
  if (std::filesystem::exists(options.correspondences_file)) {
    try {
      retarget::ReadCorrespondences(options.correspondences_file);
    } catch (const InputError& e) {
      // The page shows it too (GET /api/correspondences); saving replaces it.
      spdlog::error("correspond: {}", e.what());
    }
  }
  s.Routes();
}

Server::~Server() = default;

std::string Server::load_error() const {
  std::lock_guard lock(impl_->inputs_mutex);
  return impl_->load_error;
}

void Server::Impl::Routes() {
  if (std::filesystem::is_directory(options.web_root)) {
    http.set_mount_point("/", options.web_root.string());
  } else {
    const std::string why = "The page was not built (" + options.web_root.string() +
                            " is missing: node and npm were not found when scanimate was built; "
                            "scripts/setup installs them). The API under /api/ works.";
    http.Get("/", [why](const httplib::Request&, httplib::Response& res) {
      res.set_content("<!doctype html><title>scanimate correspond</title><p>" + why + "</p>",
                      "text/html");
    });
  }
  http.set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, const std::exception_ptr& error) {
        std::string message = "internal error";
        int status = 500;
        try {
          std::rethrow_exception(error);
        } catch (const InputError& e) {
          message = e.what();
          status = 422;
        } catch (const std::exception& e) {
          message = e.what();
        }
        spdlog::warn("correspond: {} {}: {}", req.method, req.path, message);
        Answer(res, status, {{"error", message}});
      });

  http.Get("/api/session", [this](const httplib::Request&, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    const LabelledTemplate& template_files = in->template_files;
    json segments = json::array();
    for (int b = 0; b < kNumBones; ++b) segments.push_back(tracking::BoneName(b));
    json poses = json::array();
    for (const auto& pose : TestPoses(*in->body)) poses.push_back(pose.name);
    Answer(res, 200,
           {{"template",
             {{"file", template_files.reference_file.string()},
              {"vertices", template_files.reference.V.rows()},
              {"triangles", template_files.reference.F.rows()},
              {"segments", segments}}},
            {"scan",
             {{"file", options.scan_file.string()},
              {"vertices", in->scan.V.rows()},
              {"triangles", in->scan.F.rows()},
              {"components", in->scan_components}}},
            {"correspondences_file", options.correspondences_file.string()},
            {"preview_poses", poses}});
  });
  http.Get("/api/mesh/template", [this](const httplib::Request&, httplib::Response& res) {
    if (const auto in = Ready(res))
      res.set_content(MeshBytes(in->template_files.reference.V, in->template_files.reference.F),
                      kBinary);
  });
  http.Get("/api/mesh/scan", [this](const httplib::Request&, httplib::Response& res) {
    if (const auto in = Ready(res)) res.set_content(MeshBytes(in->scan.V, in->scan.F), kBinary);
  });
  http.Get("/api/template/labels", [this](const httplib::Request&, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    json bones = json::array();
    for (int b = 0; b < kNumBones; ++b) bones.push_back(tracking::BoneName(b));
    Answer(res, 200,
           {{"version", 1}, {"bones", bones}, {"triangle_bone", in->template_files.labels}});
  });
  http.Get("/api/correspondences", [this](const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(file_mutex);
    if (!std::filesystem::exists(options.correspondences_file)) {
      Answer(res, 200,
             {{"version", 2}, {"pairs", json::array()}, {"fixed_components", json::array()}});
      return;
    }
    res.set_content(
        retarget::CorrespondencesJson(retarget::ReadCorrespondences(options.correspondences_file)),
        kJson);
  });
  http.Post("/api/check", [this](const httplib::Request& req, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    Answer(
        res, 200,
        ReviewJson(ReviewCorrespondences(Parse(req), *in->body, in->scan, "the page's markers")));
  });
  http.Post("/api/correspondences", [this](const httplib::Request& req, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    Correspondences c;
    try {
      c = Parse(req);
    } catch (const InputError& e) {
      Answer(res, 400, {{"error", e.what()}});
      return;
    }
    json answer = ReviewJson(
        ReviewCorrespondences(c, *in->body, in->scan, options.correspondences_file.string()));
    {
      std::lock_guard lock(file_mutex);
      retarget::WriteCorrespondences(options.correspondences_file, c);
    }
    spdlog::info("correspond: {} markers, {} fixed components saved to {}", c.pairs.size(),
                 c.fixed_components.size(), options.correspondences_file.string());
    answer["saved"] = options.correspondences_file.string();
    Answer(res, 200, answer);
  });
  http.Post("/api/suggest", [this](const httplib::Request& req, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    Correspondences anchors = req.body.empty() ? Correspondences{} : Parse(req);
    anchors.source = "the page's anchors";
    const Suggestion suggestion =
        SuggestCorrespondences(*in->body, in->scan, anchors, {}, "the suggestion");
    json answer = json::parse(retarget::CorrespondencesJson(suggestion.correspondences));
    answer["notes"] = suggestion.notes;
    answer["unsure"] = suggestion.unsure;
    for (const auto& note : suggestion.notes) spdlog::info("correspond: suggest: {}", note);
    Answer(res, 200, answer);
  });
  http.Post("/api/preview", [this](const httplib::Request& req, httplib::Response& res) {
    const auto in = Ready(res);
    if (!in) return;
    const std::vector<PreviewFrame> frames = RetargetToTestPoses(*in->body, in->scan, Parse(req));
    std::string out = "SCNP";
    AppendU32(&out, static_cast<std::uint32_t>(frames.size()));
    AppendU32(&out, static_cast<std::uint32_t>(in->scan.V.rows()));
    for (const auto& frame : frames) {
      AppendU32(&out, static_cast<std::uint32_t>(frame.name.size()));
      out += frame.name;
      out.append((4 - frame.name.size() % 4) % 4, '\0');
      for (int v = 0; v < frame.scan.rows(); ++v)
        for (int d = 0; d < 3; ++d) {
          const float x = static_cast<float>(frame.scan(v, d));
          Append(&out, &x, 4);
        }
    }
    res.set_content(out, kBinary);
  });
}

int Server::Bind() {
  Impl& s = *impl_;
  const int port =
      s.options.port == 0
          ? s.http.bind_to_any_port(s.options.host)
          : (s.http.bind_to_port(s.options.host, s.options.port) ? s.options.port : -1);
  if (port <= 0) {
    throw InputError("--listen: cannot listen on " + s.options.host + ":" +
                     std::to_string(s.options.port) + " (" + std::strerror(errno) +
                     "; in use, or not an address of this machine?)");
  }
  return port;
}

void Server::Run() { impl_->http.listen_after_bind(); }

void Server::Stop() { impl_->http.stop(); }

}  // namespace scanimate::correspond
