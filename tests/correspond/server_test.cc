// The correspondence page's server (correspond/server.h) on a real loopback
// socket, and `scanimate correspond` as a process: its API round trips, its
// errors as the page shows them, and its stop on SIGTERM.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/correspond/server.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/sim/people.h"
#include "scanimate/tracking/template_body.h"
#include "testing/run_program.h"
#include "testing/temp_folder.h"

// After Eigen: httplib brings <resolv.h>, whose `_res` macro breaks Eigen's
// headers when they come later.
#include <httplib.h>

namespace scanimate::correspond {
namespace {

using nlohmann::json;
using test_support::TempFolder;
using ::testing::HasSubstr;

// A tracker-output folder (template_reference.obj, template_labels.json) and
// a generated scan, written once per test.
struct Files {
  TempFolder folder{"correspond_server"};
  std::filesystem::path template_folder = folder.path() / "template";
  std::filesystem::path scan = folder.path() / "scan.ply";
  std::filesystem::path correspondences = folder.path() / "c.json";
  int scan_vertices = 0, scan_triangles = 0;

  Files() {
    std::filesystem::create_directories(template_folder);
    const tracking::TemplateBody body;
    WriteMesh(template_folder / "template_reference.obj", body.ReferenceMesh(tracking::APose(45)),
              MeshFormat::kObj);
    tracking::WriteTemplateLabels(template_folder / "template_labels.json", body);
    const sim::Person person = sim::GeneratePerson({sim::PersonPreset::kShortHeavy, 0, 20000});
    WriteMesh(scan, person.rest_mesh, MeshFormat::kPlyBinary);
    scan_vertices = static_cast<int>(person.rest_mesh.V.rows());
    scan_triangles = static_cast<int>(person.rest_mesh.F.rows());
  }
  ServerOptions Options() const {
    ServerOptions o;
    o.template_folder = template_folder;
    o.scan_file = scan;
    o.correspondences_file = correspondences;
    o.web_root = folder.path() / "web";
    o.port = 0;
    return o;
  }
};

// A server on a free loopback port, stopped with the test.
class Running {
 public:
  explicit Running(const ServerOptions& options) : server_(options), port_(server_.Bind()) {
    thread_ = std::thread([this] { server_.Run(); });
  }
  ~Running() {
    server_.Stop();
    thread_.join();
  }
  httplib::Client Client() const {
    httplib::Client client("127.0.0.1", port_);
    client.set_read_timeout(60, 0);
    return client;
  }

 private:
  Server server_;
  int port_;
  std::thread thread_;
};

std::string ThreePairs() {
  return R"({"version": 2, "pairs": [{"template": 10, "target": 20, "name": "a"},
            {"template": 4000, "target": 3000}, {"template": 7000, "target": 9000}]})";
}

TEST(CorrespondServerTest, TheApiServesTheMeshesAndSavesAndReadsTheFile) {
  const Files files;
  const Running running(files.Options());
  auto client = running.Client();

  const auto session = client.Get("/api/session");
  ASSERT_TRUE(session);
  ASSERT_EQ(session->status, 200);
  const json info = json::parse(session->body);
  EXPECT_EQ(info["scan"]["triangles"], files.scan_triangles);
  EXPECT_EQ(info["template"]["triangles"], 7680);
  EXPECT_EQ(info["template"]["segments"].size(), 16u);
  EXPECT_EQ(info["scan"]["components"], 1);
  EXPECT_EQ(info["preview_poses"].size(), 3u);

  const auto mesh = client.Get("/api/mesh/scan");
  ASSERT_TRUE(mesh);
  ASSERT_GE(mesh->body.size(), 12u);
  EXPECT_EQ(mesh->body.substr(0, 4), "SCNM");
  std::uint32_t counts[2];
  std::memcpy(counts, mesh->body.data() + 4, 8);
  EXPECT_EQ(counts[0], static_cast<std::uint32_t>(files.scan_vertices));
  EXPECT_EQ(counts[1], static_cast<std::uint32_t>(files.scan_triangles));
  EXPECT_EQ(mesh->body.size(), 12u + 12u * counts[0] + 12u * counts[1]);

  const auto labels = client.Get("/api/template/labels");
  ASSERT_TRUE(labels);
  EXPECT_EQ(json::parse(labels->body)["triangle_bone"].size(), 7680u);

  // No file yet: an empty set.
  const auto empty = client.Get("/api/correspondences");
  ASSERT_TRUE(empty);
  EXPECT_EQ(json::parse(empty->body)["pairs"].size(), 0u);

  const auto saved = client.Post("/api/correspondences", ThreePairs(), "application/json");
  ASSERT_TRUE(saved);
  ASSERT_EQ(saved->status, 200) << saved->body;
  const json answer = json::parse(saved->body);
  EXPECT_EQ(answer["saved"], files.correspondences.string());
  bool few = false;
  for (const auto& w : answer["warnings"]) few |= w["kind"] == "few_markers";
  EXPECT_TRUE(few);
  EXPECT_EQ(retarget::ReadCorrespondences(files.correspondences).pairs.size(), 3u);
  const auto reread = client.Get("/api/correspondences");
  ASSERT_TRUE(reread);
  const json pairs = json::parse(reread->body)["pairs"];
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0]["name"], "a");
  EXPECT_EQ(pairs[2]["target"], 9000);
}

TEST(CorrespondServerTest, BadBodiesGetTheReasonAndTheFileIsKept) {
  const Files files;
  const Running running(files.Options());
  auto client = running.Client();
  ASSERT_TRUE(client.Post("/api/correspondences", ThreePairs(), "application/json"));

  const auto malformed =
      client.Post("/api/correspondences", "{\"version\": 2, \"pairs\": [", "application/json");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  EXPECT_THAT(json::parse(malformed->body)["error"].get<std::string>(), HasSubstr("invalid JSON"));
  EXPECT_EQ(retarget::ReadCorrespondences(files.correspondences).pairs.size(), 3u);

  const auto check =
      client.Post("/api/check", R"({"version": 2, "pairs": [{"template": 1, "target": 99999999}]})",
                  "application/json");
  ASSERT_TRUE(check);
  ASSERT_EQ(check->status, 200);
  const json review = json::parse(check->body);
  EXPECT_FALSE(review["ok"].get<bool>());
  EXPECT_EQ(review["warnings"][0]["kind"], "invalid");

  // Nothing to retarget with: the preview says why.
  const auto preview =
      client.Post("/api/preview", R"({"version": 2, "pairs": []})", "application/json");
  ASSERT_TRUE(preview);
  EXPECT_EQ(preview->status, 422);
  EXPECT_THAT(json::parse(preview->body)["error"].get<std::string>(), HasSubstr("marker"));
}

TEST(CorrespondServerTest, SuggestThenPreviewGivesTheDeformedScanPerTestPose) {
  const Files files;
  const Running running(files.Options());
  auto client = running.Client();
  const auto suggested =
      client.Post("/api/suggest", R"({"version": 2, "pairs": []})", "application/json");
  ASSERT_TRUE(suggested);
  ASSERT_EQ(suggested->status, 200) << suggested->body;
  json suggestion = json::parse(suggested->body);
  EXPECT_EQ(suggestion["pairs"].size(), 96u);
  EXPECT_FALSE(suggestion["notes"].empty());
  suggestion.erase("notes");
  suggestion.erase("unsure");

  const auto preview = client.Post("/api/preview", suggestion.dump(), "application/json");
  ASSERT_TRUE(preview);
  ASSERT_EQ(preview->status, 200) << preview->body;
  const std::string& bytes = preview->body;
  ASSERT_GE(bytes.size(), 12u);
  EXPECT_EQ(bytes.substr(0, 4), "SCNP");
  std::uint32_t header[2];
  std::memcpy(header, bytes.data() + 4, 8);
  EXPECT_EQ(header[0], 3u);
  EXPECT_EQ(header[1], static_cast<std::uint32_t>(files.scan_vertices));
  // The first pose's name, padded to 4 bytes, then its vertices.
  std::uint32_t name_length = 0;
  std::memcpy(&name_length, bytes.data() + 12, 4);
  EXPECT_EQ(bytes.substr(16, name_length), "arms raised");
  std::size_t expected = 12;
  for (const char* name : {"arms raised", "knee bent", "turn"}) {
    const std::size_t length = std::strlen(name);
    expected += 4 + length + (4 - length % 4) % 4 + 12 * header[1];
  }
  EXPECT_EQ(bytes.size(), expected);
}

TEST(CorrespondServerTest, ThePageIsServedFromTheWebRootOrSaysWhyNot) {
  const Files files;
  ServerOptions options = files.Options();
  {
    const Running running(options);  // no web root built
    auto client = running.Client();
    const auto page = client.Get("/");
    ASSERT_TRUE(page);
    EXPECT_THAT(page->body, HasSubstr("The page was not built"));
  }
  std::filesystem::create_directories(options.web_root);
  std::ofstream(options.web_root / "index.html") << "<!doctype html><title>marker page</title>";
  const Running running(options);
  auto client = running.Client();
  const auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_THAT(page->body, HasSubstr("marker page"));
}

// A template or scan that does not read leaves the server up: every API
// request answers 422 with the reason (what the page's banner shows) until
// the file is fixed, and then the next request reads it. A bad
// correspondences file is answered the same way until a save replaces it.
TEST(CorrespondServerTest, BadFilesAreAnsweredWithTheReasonUntilFixed) {
  const Files files;
  const std::filesystem::path good_scan = files.folder.path() / "good.ply";
  std::filesystem::copy_file(files.scan, good_scan);
  std::ofstream(files.scan, std::ios::trunc) << "ply\nformat ascii 1.0\nelement vertex 3\n"
                                                "property float x\nend_header\n0\n";
  const Running running(files.Options());
  auto client = running.Client();
  for (const char* path :
       {"/api/session", "/api/mesh/scan", "/api/mesh/template", "/api/template/labels"}) {
    const auto answer = client.Get(path);
    ASSERT_TRUE(answer) << path;
    EXPECT_EQ(answer->status, 422) << path;
    EXPECT_THAT(json::parse(answer->body)["error"].get<std::string>(),
                HasSubstr(files.scan.string()))
        << path;
  }
  const auto save = client.Post("/api/correspondences", ThreePairs(), "application/json");
  ASSERT_TRUE(save);
  EXPECT_EQ(save->status, 422);
  EXPECT_FALSE(std::filesystem::exists(files.correspondences)) << "nothing saved without meshes";

  // Fixed: the next request reads it.
  std::filesystem::copy_file(good_scan, files.scan,
                             std::filesystem::copy_options::overwrite_existing);
  const auto session = client.Get("/api/session");
  ASSERT_TRUE(session);
  ASSERT_EQ(session->status, 200) << session->body;
  EXPECT_EQ(json::parse(session->body)["scan"]["triangles"].get<int>(), files.scan_triangles);

  // A bad correspondences file: its reason, until a save replaces it.
  std::ofstream(files.correspondences) << "{\"version\": 2, \"pairs\": [{\"template\": 1}]}";
  const auto bad = client.Get("/api/correspondences");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 422);
  EXPECT_THAT(json::parse(bad->body)["error"].get<std::string>(),
              HasSubstr(files.correspondences.string() + ": pairs[0]"));
  ASSERT_TRUE(client.Post("/api/correspondences", ThreePairs(), "application/json"));
  const auto replaced = client.Get("/api/correspondences");
  ASSERT_TRUE(replaced);
  EXPECT_EQ(replaced->status, 200);

  // Neither a session nor a tracker output: named the same way.
  ServerOptions options = files.Options();
  options.template_folder = files.folder.path();
  const Server server(options);
  EXPECT_THAT(server.load_error(), HasSubstr("is neither a session"));
}

// The real program: it prints its address, serves, and SIGTERM ends it with
// exit 0 and the file saved intact.
TEST(CorrespondCommandTest, TheProgramServesUntilSigterm) {
  const Files files;
  const std::filesystem::path log = files.folder.path() / "out.txt";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::freopen(log.c_str(), "w", stdout);
    execl(SCANIMATE_EXE, SCANIMATE_EXE, "correspond", "--template", files.template_folder.c_str(),
          "--scan", files.scan.c_str(), "--correspondences", files.correspondences.c_str(),
          "--listen", "127.0.0.1:0", "--web-root", files.folder.path().c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int port = 0;
  for (int k = 0; k < 600 && port == 0; ++k) {  // at most 60 s
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t at = text.find("http://127.0.0.1:");
    if (at != std::string::npos && text.find('/', at + 17) != std::string::npos)
      port = std::atoi(text.c_str() + at + 17);
  }
  ASSERT_GT(port, 0) << "no address printed";
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(30, 0);
  const auto saved = client.Post("/api/correspondences", ThreePairs(), "application/json");
  ASSERT_TRUE(saved);
  EXPECT_EQ(saved->status, 200);
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  for (int k = 0; k < 100 && waitpid(pid, &status, WNOHANG) == 0; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(WIFEXITED(status)) << "still running 10 s after SIGTERM, or killed by signal "
                                 << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(retarget::ReadCorrespondences(files.correspondences).pairs.size(), 3u);
}

TEST(CorrespondCommandTest, ABadListenAddressOrAMissingOptionIsOneLine) {
  const Files files;
  const auto bad = test_support::RunCommand(
      std::string(SCANIMATE_EXE) + " correspond --template " +
      test_support::Quote(files.template_folder) + " --scan " + test_support::Quote(files.scan) +
      " --correspondences " + test_support::Quote(files.correspondences) +
      " --listen nowhere 2>&1");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.output, HasSubstr("--listen: 'nowhere' is not HOST:PORT"));
  const auto missing =
      test_support::RunCommand(std::string(SCANIMATE_EXE) + " correspond suggest --scan " +
                               test_support::Quote(files.scan) + " --out x.json 2>&1");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.output, HasSubstr("correspond suggest: --template is required"));
}

TEST(CorrespondCommandTest, SuggestWritesAFileTheRetargetCoreTakes) {
  const Files files;
  const std::filesystem::path out = files.folder.path() / "suggested.json";
  const auto run = test_support::RunCommand(
      std::string(SCANIMATE_EXE) + " correspond suggest --template " +
      test_support::Quote(files.template_folder) + " --scan " + test_support::Quote(files.scan) +
      " --out " + test_support::Quote(out) + " 2>&1");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("template posed onto the scan from its rest pose"));
  EXPECT_EQ(retarget::ReadCorrespondences(out).pairs.size(), 96u);
}

}  // namespace
}  // namespace scanimate::correspond
