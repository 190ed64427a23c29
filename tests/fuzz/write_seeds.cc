// Writes the fuzz targets' seed corpus: valid messages of every kind and
// mask encoding, made with the real encoders (built with the project's
// compiler), one folder per target.
//
//   fuzz_write_seeds OUTPUT_FOLDER
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "fuzz_frames.h"
#include "scanimate/core/camera.h"
#include "scanimate/core/session.h"
#include "scanimate/net/wire.h"
#include "scanimate/retarget/correspondences.h"

namespace scanimate::net {
namespace {

namespace fs = std::filesystem;

void Write(const fs::path& folder, const std::string& name, const Bytes& bytes) {
  fs::create_directories(folder);
  std::ofstream out(folder / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + (folder / name).string());
}

cv::Mat Blob(int width, int height, int k) {
  cv::Mat mask(height, width, CV_8UC1, cv::Scalar(0));
  cv::ellipse(mask, {width / 2 + k, height / 2}, {width / 8 + 1, height / 3 + 1}, 10.0 * k, 0, 360,
              cv::Scalar(255), -1);
  cv::circle(mask, {width / 2, height / 6}, height / 10 + 1, cv::Scalar(255), -1);
  return mask;
}

Bytes FileBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The file readers' seeds: files written by the real writers.
int WriteFileSeeds(const fs::path& out) {
  const fs::path scratch = out / "scratch";
  fs::create_directories(scratch);
  Calibration calibration;
  for (int k = 0; k < 2; ++k) {
    Camera camera;
    camera.name = "cam" + std::to_string(k);
    camera.intrinsics = {.width = 32,
                         .height = 24,
                         .fx = 30,
                         .fy = 30,
                         .cx = 16,
                         .cy = 12,
                         .distortion = {0.01 * k, 0, 0, 0, 0}};
    camera.translation_cam_from_world = Eigen::Vector3d(0, 0.5 * k, 3);
    calibration.cameras.push_back(camera);
  }
  WriteCalibration(scratch / "calibration.yaml", calibration);
  Write(out / "calibration", "two_cameras", FileBytes(scratch / "calibration.yaml"));

  retarget::Correspondences correspondences;
  correspondences.pairs = {{0, 3, "left_knee"}, {7, 1, ""}, {12, 40, "head"}};
  retarget::WriteCorrespondences(scratch / "correspondences.json", correspondences);
  Write(out / "correspondences", "three_pairs", FileBytes(scratch / "correspondences.json"));

  // session.yaml, a NUL, cam0's timestamps.csv (fuzz_session.cc).
  SessionInfo info;
  info.width = 4;
  info.height = 3;
  info.cameras = {"cam0", "cam1"};
  info.start_time_utc = "2026-12-12T10:00:00Z";
  info.notes["performer"] = "average";
  {
    SessionWriter writer(scratch / "session", info);
    writer.WriteFrame(0, {.frame_index = 0, .device_timestamp_ns = 5, .host_timestamp_ns = 9},
                      cv::Mat(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
    writer.WriteFrame(
        0, {.frame_index = 2, .device_timestamp_ns = 80000005, .host_timestamp_ns = 80000009},
        cv::Mat(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
    writer.Finish();
  }
  Bytes session = FileBytes(scratch / "session/session.yaml");
  session.push_back(0);
  const Bytes timestamps = FileBytes(scratch / "session/cam0/timestamps.csv");
  session.insert(session.end(), timestamps.begin(), timestamps.end());
  Write(out / "session", "two_cameras", session);

  // acquire.yaml with every key (the shipped /etc file is a seed too:
  // tests/fuzz/fuzzing.cmake copies it).
  const std::string acquire =
      "host: capture-2\n"
      "publish: \"tcp://[::1]:*\"\n"
      "control: ipc:///run/scanimate/control\n"
      "security:\n  mode: curve\n  secret_key: keys/a.key_secret\n  authorised_keys: keys/clients\n"
      "silhouette:\n  method: mog2\n  mask_encoding: png\n"
      "preview:\n  max_side: 160\n  quality: 50\n"
      "watchdog_interval_s: 0.5\n"
      "cameras:\n"
      "  - name: cam0\n    uri: \"replay:///s%20a?camera=cam0&loop=1&rate=fast\"\n"
      "    background: plates/cam0.png\n    rig_index: 3\n    exposure_us: 800.5\n"
      "    gain_db: -3\n    frame_rate: 50\n    width: 640\n    height: 480\n"
      "    pixel_format: BayerRG8\n    trigger: hardware\n    trigger_line: Line1\n"
      "    ptp: yes\n    debayer: true\n    packet_resend: false\n"
      "  - {name: cam1, uri: 'sim://?camera=1&width=32', background: /b.png, trigger: software}\n";
  Write(out / "acquire_config", "every_key", Bytes(acquire.begin(), acquire.end()));

  // Command lines (fuzz_command_line.cc: the arguments after `scanimate`,
  // NUL-separated): each subcommand with most of its options.
  const std::vector<std::vector<std::string>> command_lines = {
      {"retarget", "--template-ref", "t.obj",  "--template-poses",
       "p.pc2",    "--target",       "s.ply",  "--correspondences",
       "c.json",   "--out",          "o",      "--format",
       "pc2",      "--method",       "direct", "--ordering",
       "amd",      "--translation",  "none",   "--body-scale",
       "1.5",      "--threads",      "4",      "--overwrite",
       "--quiet"},
      {"-v", "example", "--out", "e", "--segments", "3", "--frames", "10", "--target-triangles",
       "600", "--seed", "7"},
      {"sim",
       "--out",
       "s",
       "--performer",
       "child",
       "--triangles",
       "20000",
       "--rest-pose",
       "t",
       "--performer-seed",
       "3",
       "--motion",
       "generated",
       "--duration",
       "2",
       "--frames",
       "5",
       "--cameras",
       "2",
       "--width",
       "64",
       "--height",
       "48",
       "--fps",
       "30",
       "--radius",
       "3",
       "--fov",
       "50",
       "--k1",
       "-0.1",
       "--noise",
       "1",
       "--bayer",
       "--drop-rate",
       "0.1",
       "--dark",
       "0:1:2",
       "--disconnect",
       "1:3",
       "--lighting-change",
       "2:0.5",
       "--flicker",
       "0.2",
       "--quiet"},
      {"sim", "--out", "c", "--calibration-board", "charuco", "--cameras", "4"},
      {"scan", "--out", "o", "--performer", "makehuman:heavy_male", "--makehuman-dir", "m",
       "--makehuman-subdivisions", "0", "--template", "s", "--markers-per-segment", "4"},
      {"acquire", "--config", "acquire.yaml"},
      {"record", "--config", "a.yaml", "--out", "r", "--frames", "10", "--duration", "1.5",
       "--calibration", "c.yaml", "--no-masks", "--no-disk-check"},
      {"sim", "--help"},
  };
  for (std::size_t i = 0; i < command_lines.size(); ++i) {
    Bytes joined;
    for (const std::string& arg : command_lines[i]) {
      if (!joined.empty()) joined.push_back(0);
      joined.insert(joined.end(), arg.begin(), arg.end());
    }
    Write(out / "command_line", command_lines[i][0] + "_" + std::to_string(i), joined);
  }

  fs::remove_all(scratch);
  return 4 + static_cast<int>(command_lines.size());
}

int Run(const fs::path& out) {
  int count = WriteFileSeeds(out);
  for (int k = 0; k < 3; ++k) {
    SilhouetteMessage sil;
    sil.envelope = {.sender = "camhost" + std::to_string(k), .sequence = std::uint64_t(k)};
    sil.camera = k;
    sil.camera_name = "cam" + std::to_string(k);
    sil.stamp = {.frame_index = 10 + k, .device_timestamp_ns = 1000 * k, .host_timestamp_ns = 7};
    sil.mask = Blob(16 + 24 * k, 12 + 18 * k, k);
    sil.flags = k == 2 ? kFlagDark : 0;
    if (k == 1) SetPreview(cv::Mat(24, 32, CV_8UC3, cv::Scalar(9, 99, 199)), 16, 50, &sil);
    for (MaskEncoding encoding : {MaskEncoding::kRle, MaskEncoding::kPng}) {
      const WireMessage wire = EncodeSilhouette(sil, encoding);
      Write(out / "silhouette", std::string(ToString(encoding)) + "_" + std::to_string(k),
            fuzz::JoinFrames(wire.frames));
      ++count;
    }
    // RLE target: 4 bytes of size, then the runs.
    Bytes rle = {static_cast<std::uint8_t>(sil.mask.cols - 1), 0,
                 static_cast<std::uint8_t>(sil.mask.rows - 1), 0};
    const Bytes runs = EncodeMaskRle(sil.mask);
    rle.insert(rle.end(), runs.begin(), runs.end());
    Write(out / "mask_rle", "blob_" + std::to_string(k), rle);

    PoseMessage pose;
    pose.envelope = {.sender = "tracker", .sequence = std::uint64_t(k)};
    pose.stamp = sil.stamp;
    for (int i = 0; i < kNumPoseParameters; ++i) pose.parameters.push_back(0.01 * i * (k + 1));
    pose.vertices = VerticesF::Random(k * 4, 3);
    Write(out / "pose", "pose_" + std::to_string(k), fuzz::JoinFrames(EncodePose(pose).frames));

    ScanMessage scan;
    scan.envelope = {.sender = "retarget", .sequence = std::uint64_t(k)};
    scan.stamp = sil.stamp;
    scan.scan_id = k == 0 ? "" : "scan" + std::to_string(k) + ".ply";
    scan.vertices = VerticesF::Random(k * 5, 3);
    Write(out / "scan", "scan_" + std::to_string(k), fuzz::JoinFrames(EncodeScan(scan).frames));
    count += 3;
  }
  std::cout << "fuzz_write_seeds: " << count << " seeds in " << out.string() << "\n";
  return 0;
}

}  // namespace
}  // namespace scanimate::net

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_write_seeds OUTPUT_FOLDER\n";
    return 2;
  }
  try {
    return scanimate::net::Run(argv[1]);
  } catch (const std::exception& e) {
    std::cerr << "fuzz_write_seeds: " << e.what() << "\n";
    return 1;
  }
}
