// The retarget daemon's start-up time and per-frame latency on the studio's
// workload (docs/retargetd.md "Measured"): a generated walk's posed template
// (retarget_workload.h, cached) published as `pose` messages at the rig's
// rate over TCP on loopback to a RetargetDaemon on its own thread, its `scan`
// messages received back. Prints the start-up time (the constructor:
// reading, factorising) and, from the daemon's status, the latency from
// receiving a pose to publishing its scan, and from the pose's capture
// timestamp (stamped when sent) to publishing (so the wire both ways is in
// it), median and p95; the last line one JSON object.
//
//   bench_retargetd [--triangles 100000] [--frames 100] [--fps 25] [--threads 0]
//                   [--method fast|direct] [--cache DIR]
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "bench_cli.h"
#include "retarget_workload.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/retarget/retarget_daemon.h"

namespace scanimate::retarget::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using scanimate::bench::JsonNumber;

struct Options {
  int triangles = 100000;
  int frames = 100;
  double fps = 25;
  int threads = 0;
  RetargetMethod method = RetargetMethod::kFast;
  fs::path cache;
};

std::int64_t RealtimeNs() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000LL + now.tv_nsec;
}

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

nlohmann::json QueryStatus(zmq::context_t& context, const std::string& endpoint) {
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 5000);
  control.set(zmq::sockopt::linger, 0);
  control.connect(endpoint);
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  if (!control.recv(reply)) return {};
  return nlohmann::json::parse(reply.to_string());
}

int Run(const Options& o) {
  CheckOutputLocation(o.cache, "--cache");
  SessionSpec session;
  session.clip = "walk";
  session.performer_meshes = false;
  ScanSpec scan_spec;
  scan_spec.triangles = o.triangles;
  std::printf("inputs: generated walk, scan short_heavy %d triangles (cached in %s)\n", o.triangles,
              o.cache.string().c_str());
  const SimulatedTake take = LoadTake(o.cache, session, o.frames);
  const LabelledScan scan = LoadScan(o.cache, scan_spec);
  const Correspondences markers =
      SuggestMarkers(take.template_reference, take.template_labels, scan, 96);
  const fs::path inputs = o.cache / ("retargetd_" + scan_spec.Name());
  fs::create_directories(inputs);
  WriteMesh(inputs / "template_reference.obj", take.template_reference, MeshFormat::kObj);
  WriteMesh(inputs / "scan.ply", scan.mesh, MeshFormat::kPlyBinary);
  WriteCorrespondences(inputs / "correspondences.json", markers);

  RetargetDaemonConfig config;
  zmq::context_t context;
  zmq::socket_t poses(context, zmq::socket_type::pub);
  poses.set(zmq::sockopt::linger, 0);
  poses.bind("tcp://127.0.0.1:*");
  config.subscribe = {poses.get(zmq::sockopt::last_endpoint)};
  config.publish = "tcp://127.0.0.1:*";
  config.control = "tcp://127.0.0.1:*";
  config.template_reference = inputs / "template_reference.obj";
  config.target = inputs / "scan.ply";
  config.correspondences = inputs / "correspondences.json";
  config.scan_id = "scan.ply";
  config.retarget.method = o.method;
  config.retarget.num_threads = o.threads;

  const Clock::time_point start = Clock::now();
  RetargetDaemon daemon(config);
  const double startup_s = Seconds(start);
  const RetargetSetupSummary& setup = daemon.setup_summary();
  std::printf(
      "start-up %.2f s (factorisation %.2f s, set-up %.2f s); %d vertices, %d triangles; "
      "per frame: %s\n",
      startup_s, setup.factor_seconds, setup.setup_seconds, setup.target_vertices,
      setup.target_triangles, setup.frame_strategy.c_str());
  std::atomic<bool> stop{false};
  std::thread runner([&] { daemon.Run(stop); });
  zmq::socket_t scans(context, zmq::socket_type::sub);
  scans.set(zmq::sockopt::rcvtimeo, 10);
  scans.set(zmq::sockopt::linger, 0);
  scans.set(zmq::sockopt::subscribe, "scan");
  scans.connect(daemon.publish_endpoint());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // both subscriptions up

  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / o.fps));
  const int frames = static_cast<int>(take.template_poses.size());
  int received = 0;
  const Clock::time_point first = Clock::now();
  for (int k = 0; k < frames; ++k) {
    std::this_thread::sleep_until(first + k * period);
    net::PoseMessage pose;
    pose.envelope.sender = "bench";
    pose.envelope.sequence = static_cast<std::uint64_t>(k);
    pose.stamp = {k, 0, RealtimeNs()};
    pose.parameters.assign(net::kNumPoseParameters, 0.0);
    pose.vertices = take.template_poses[k].cast<float>();
    net::SendMessage(poses, net::EncodePose(pose));
    net::WireMessage message;
    while (net::ReceiveMessage(scans, &message, zmq::recv_flags::dontwait)) ++received;
  }
  const Clock::time_point drain = Clock::now();
  while (received < frames && Seconds(drain) < 5) {
    net::WireMessage message;
    if (net::ReceiveMessage(scans, &message)) ++received;
  }
  const nlohmann::json status = QueryStatus(context, daemon.control_endpoint());
  stop = true;
  runner.join();
  if (status.is_null()) throw std::runtime_error("the daemon's control socket did not answer");
  std::printf("%d poses sent at %.1f fps, %d scans received; daemon: %s\n", frames, o.fps, received,
              status.dump().c_str());
  std::printf(
      "{\"scan_triangles\": %d, \"frames\": %d, \"received\": %d, \"startup_s\": %s, "
      "\"factor_s\": %s, \"latency_median_ms\": %s, \"latency_p95_ms\": %s, "
      "\"capture_latency_median_ms\": %s, \"capture_latency_p95_ms\": %s, \"skipped\": %d, "
      "\"dropped\": %d}\n",
      setup.target_triangles, frames, received, JsonNumber(startup_s, "%.2f").c_str(),
      JsonNumber(setup.factor_seconds, "%.2f").c_str(),
      JsonNumber(status["latency_ms"].get<double>(), "%.1f").c_str(),
      JsonNumber(status["latency_p95_ms"].get<double>(), "%.1f").c_str(),
      JsonNumber(status["capture_latency_ms"].get<double>(), "%.1f").c_str(),
      JsonNumber(status["capture_latency_p95_ms"].get<double>(), "%.1f").c_str(),
      status["skipped"].get<int>(), status["dropped"].get<int>());
  return app::kExitOk;
}

}  // namespace
}  // namespace scanimate::retarget::bench

int main(int argc, char** argv) {
  using namespace scanimate::retarget;
  bench::Options o;
  const char* tmp = std::getenv("TMPDIR");
  o.cache = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / "scanimate_bench_retarget";
  CLI::App cli{"The retarget daemon's start-up time and per-frame latency (docs/retargetd.md)"};
  cli.add_option("--triangles", o.triangles, "Scan triangles (20000..500000)")
      ->check(scanimate::bench::BoundedCount(20000, 500000))
      ->capture_default_str();
  cli.add_option("--frames", o.frames, "Poses sent")
      ->check(scanimate::bench::BoundedCount(10, 100000))
      ->capture_default_str();
  cli.add_option("--fps", o.fps, "Rate the poses are sent at")
      ->check(scanimate::bench::FiniteNumber(1, 1000))
      ->capture_default_str();
  cli.add_option("--threads", o.threads, "Retarget threads; 0: all cores")
      ->check(scanimate::bench::BoundedCount(0, 256))
      ->capture_default_str();
  scanimate::bench::AddChoice(
      &cli, "--method", o.method,
      {{"fast", RetargetMethod::kFast}, {"direct", RetargetMethod::kDirect}},
      "fast or direct; default fast");
  cli.add_option("--cache", o.cache, "Folder of the generated inputs (shared with bench_retarget)");
  return scanimate::bench::ParseAndRun(cli, argc, argv, [&o] { return bench::Run(o); });
}
