// `scanimate status` (net/studio_status.h): real ROUTER control sockets on
// loopback answering as the daemons do (net::AnswerControlRequests, the
// daemons' own code), one bound but silent, one port with nothing behind
// it; the targets read from a folder of configs; the answers as JSON and
// as a screen; the real program with --json and with two refreshes. Every
// wait is bounded.
#include "scanimate/net/studio_status.h"

#include <sys/wait.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "scanimate/net/daemon_sockets.h"
#include "testing/temp_folder.h"

namespace scanimate::net {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test_support::TempFolder;
using ::testing::HasSubstr;

int FreePort() {
  zmq::context_t context;
  zmq::socket_t probe(context, zmq::socket_type::rep);
  probe.bind("tcp://127.0.0.1:*");
  const std::string endpoint = probe.get(zmq::sockopt::last_endpoint);
  return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
}

// A control socket on its own thread answering `status` with `reply`
// (empty: bound, but never answers).
class FakeDaemon {
 public:
  FakeDaemon(zmq::context_t& context, std::string reply)
      : socket_(context, zmq::socket_type::router), reply_(std::move(reply)) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.bind("tcp://127.0.0.1:*");
    endpoint_ = socket_.get(zmq::sockopt::last_endpoint);
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        std::vector<zmq::pollitem_t> items = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
        zmq::poll(items, std::chrono::milliseconds(10));
        if (reply_.empty()) continue;
        AnswerControlRequests(socket_, [this](const std::string& request) {
          return request == "status" ? reply_ : UnknownRequestReply(request);
        });
      }
    });
  }
  ~FakeDaemon() {
    stop_ = true;
    thread_.join();
  }
  const std::string& endpoint() const { return endpoint_; }
  std::string port() const { return endpoint_.substr(endpoint_.rfind(':') + 1); }

 private:
  zmq::socket_t socket_;
  std::string reply_;
  std::string endpoint_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Answers shaped as the daemons' (docs/acquire.md, track.md, retargetd.md).
const char* kAcquireReply =
    R"({"host": "capture-1", "cameras": [
      {"name": "cam0", "uri": "replay://x", "state": "streaming", "fps": 25.0, "frames": 100,
       "drops": 2, "published": 98, "latency_ms": 11.5, "last_error": ""},
      {"name": "cam1", "uri": "replay://y", "state": "disconnected", "fps": 0.0, "frames": 50,
       "drops": 5, "published": 45, "latency_ms": 0, "last_error": "cable"}]})";
const char* kTrackerReply =
    R"({"name": "tracker", "state": "tracking", "fps": 24.5, "latency_ms": 31.25, "iou": 0.93,
        "min_iou": 0.875, "lost_frames": 1, "skipped_sets": 0, "dropped_messages": 3,
        "late_frames": 2, "last_error": "frame 7: lost"})";
const char* kRetargetReply =
    R"({"name": "retargetd", "state": "running", "fps": 24.0, "latency_ms": 40.5,
        "latency_p95_ms": 55.0, "capture_latency_ms": 120.0, "capture_latency_p95_ms": 150.0,
        "frames_out": 99, "skipped": 1, "dropped": 0, "last_error": ""})";

void WriteText(const fs::path& file, const std::string& text) { std::ofstream(file) << text; }

TEST(StudioStatusTest, ConnectableEndpointsReplaceWildcards) {
  EXPECT_EQ(ConnectableEndpoint("tcp://0.0.0.0:5561"), "tcp://127.0.0.1:5561");
  EXPECT_EQ(ConnectableEndpoint("tcp://*:5571"), "tcp://127.0.0.1:5571");
  EXPECT_EQ(ConnectableEndpoint("tcp://[::]:5551"), "tcp://[::1]:5551");
  EXPECT_EQ(ConnectableEndpoint("tcp://10.0.0.2:5551"), "tcp://10.0.0.2:5551");
  EXPECT_EQ(ConnectableEndpoint("ipc:///run/x"), "ipc:///run/x");
}

// The studio of four daemons: configs in a folder, two answering, one
// silent, one absent; then the same through `scanimate status`.
class StudioTest : public ::testing::Test {
 protected:
  void SetUp() override {
    acquire_ = std::make_unique<FakeDaemon>(context_, kAcquireReply);
    silent_ = std::make_unique<FakeDaemon>(context_, "");
    tracker_ = std::make_unique<FakeDaemon>(context_, kTrackerReply);
    retarget_ = std::make_unique<FakeDaemon>(context_, kRetargetReply);
    absent_port_ = FreePort();
    WriteText(temp_ / "acquire-1.yaml", "host: capture-1\ncontrol: " + acquire_->endpoint() + "\n");
    WriteText(temp_ / "acquire-2.yaml", "host: capture-2\ncontrol: " + silent_->endpoint() + "\n");
    // As a daemon binds it: every interface.
    WriteText(temp_ / "track.yaml",
              "calibration: c.yaml\ncontrol: tcp://0.0.0.0:" + tracker_->port() + "\n");
    WriteText(temp_ / "retarget.yaml",
              "control: tcp://127.0.0.1:" + std::to_string(absent_port_) + "\n");
    WriteText(temp_ / "other.yaml", "control: tcp://127.0.0.1:1\n");
  }

  zmq::context_t context_;
  TempFolder temp_{"studio_status"};
  std::unique_ptr<FakeDaemon> acquire_, silent_, tracker_, retarget_;
  int absent_port_ = 0;
};

TEST_F(StudioTest, AsksEveryDaemonAndShowsTheUnreachableAsSuch) {
  const std::vector<StatusTarget> targets = TargetsFromConfigFolder(temp_.path());
  ASSERT_EQ(targets.size(), 4u) << "acquire-1, acquire-2, track, retarget; not other.yaml";
  EXPECT_EQ(targets[0].kind, DaemonKind::kAcquire);
  EXPECT_EQ(targets[1].label, "acquire-2.yaml");
  EXPECT_EQ(targets[2].kind, DaemonKind::kTracker);
  EXPECT_EQ(targets[2].endpoint, "tcp://127.0.0.1:" + tracker_->port());
  EXPECT_EQ(targets[3].kind, DaemonKind::kRetarget);

  const std::vector<DaemonAnswer> answers =
      QueryDaemons(context_, targets, std::chrono::milliseconds(2000));
  ASSERT_EQ(answers.size(), 4u);
  EXPECT_TRUE(answers[0].reachable) << answers[0].error;
  EXPECT_FALSE(answers[1].reachable);
  EXPECT_THAT(answers[1].error, HasSubstr("no answer within 2000 ms"));
  EXPECT_TRUE(answers[2].reachable) << answers[2].error;
  EXPECT_FALSE(answers[3].reachable);

  const json status = json::parse(StudioStatusJson(answers));
  ASSERT_EQ(status["daemons"].size(), 4u);
  EXPECT_EQ(status["daemons"][0]["kind"], "acquire");
  EXPECT_EQ(status["daemons"][0]["state"], "1/2 streaming");
  EXPECT_EQ(status["daemons"][0]["status"]["cameras"][1]["drops"], 5);
  EXPECT_EQ(status["daemons"][1]["state"], "unreachable");
  EXPECT_TRUE(status["daemons"][1]["status"].is_null());
  EXPECT_EQ(status["daemons"][2]["state"], "tracking");
  EXPECT_DOUBLE_EQ(status["daemons"][2]["status"]["iou"].get<double>(), 0.93);
  EXPECT_EQ(status["summary"]["reachable"], 2);
  EXPECT_EQ(status["summary"]["cameras"], 2);
  EXPECT_EQ(status["summary"]["cameras_streaming"], 1);
  EXPECT_EQ(status["summary"]["camera_drops"], 7);
  EXPECT_DOUBLE_EQ(status["summary"]["latency_ms"]["acquire"].get<double>(), 11.5);
  EXPECT_DOUBLE_EQ(status["summary"]["latency_ms"]["tracker"].get<double>(), 31.25);
  EXPECT_FALSE(status["summary"]["latency_ms"].contains("retarget"));

  const std::string screen = RenderStudioStatus(answers);
  EXPECT_THAT(screen, HasSubstr("cam0"));
  EXPECT_THAT(screen, HasSubstr("drops 5, published 45, cable"));
  EXPECT_THAT(screen, HasSubstr("IoU 0.930 (min 0.875), lost 1"));
  EXPECT_THAT(screen, HasSubstr("last error: frame 7: lost"));
  EXPECT_THAT(screen, HasSubstr("unreachable"));
  EXPECT_THAT(screen, HasSubstr("no answer within 2000 ms"));
}

TEST_F(StudioTest, ARetargetDaemonGivesTheEndToEndLatency) {
  StatusTarget target;
  target.kind = DaemonKind::kRetarget;
  target.endpoint = retarget_->endpoint();
  const std::vector<DaemonAnswer> answers =
      QueryDaemons(context_, {target}, std::chrono::milliseconds(5000));
  ASSERT_TRUE(answers[0].reachable) << answers[0].error;
  const json status = json::parse(StudioStatusJson(answers));
  EXPECT_DOUBLE_EQ(status["summary"]["latency_ms"]["retarget"].get<double>(), 40.5);
  EXPECT_DOUBLE_EQ(status["summary"]["latency_ms"]["end_to_end"].get<double>(), 120.0);
  EXPECT_THAT(RenderStudioStatus(answers), HasSubstr("end to end 120.0 ms (p95 150.0)"));
}

struct CommandResult {
  int exit_code = -1;
  std::string output;
};

CommandResult RunCommand(const std::string& command) {
  CommandResult run;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[4096];
  std::size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) run.output.append(buffer, n);
  const int status = pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

TEST_F(StudioTest, TheProgramPrintsJsonOnceAndRedrawsTheScreen) {
  const std::string program = std::string(SCANIMATE_EXE) + " status --config-dir " +
                              temp_.path().string() + " --timeout-ms 1500";
  CommandResult run = RunCommand("timeout 60 " + program + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const json status = json::parse(run.output, nullptr, false);
  ASSERT_TRUE(status.is_object()) << run.output;
  ASSERT_EQ(status["daemons"].size(), 4u);
  EXPECT_EQ(status["daemons"][0]["state"], "1/2 streaming");
  EXPECT_EQ(status["daemons"][1]["reachable"], false);
  EXPECT_EQ(status["daemons"][2]["status"]["lost_frames"], 1);
  EXPECT_EQ(status["daemons"][3]["state"], "unreachable");

  run = RunCommand("timeout 60 " + program + " --count 2 --interval 0.1");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::size_t redraws = 0;
  for (std::size_t at = run.output.find("\x1b[H\x1b[2J"); at != std::string::npos;
       at = run.output.find("\x1b[H\x1b[2J", at + 1))
    ++redraws;
  EXPECT_EQ(redraws, 2u) << run.output;
  EXPECT_THAT(run.output, HasSubstr("scanimate status"));
  EXPECT_THAT(run.output, HasSubstr("cam1"));

  // Endpoints on the command line instead of the configs.
  run = RunCommand("timeout 60 " + std::string(SCANIMATE_EXE) + " status --json --tracker " +
                   tracker_->endpoint());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(json::parse(run.output)["daemons"][0]["state"], "tracking");

  // No daemons at all: a clear error.
  TempFolder empty("studio_status_empty");
  run = RunCommand(std::string(SCANIMATE_EXE) + " status --json --config-dir " +
                   empty.path().string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.output, HasSubstr("no acquire.yaml"));
}

}  // namespace
}  // namespace scanimate::net
