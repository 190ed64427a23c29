// Writes the fuzz targets' seed corpus: valid messages of every kind and
// mask encoding, made with the real encoders (built with the project's
// compiler), one folder per target.
//
//   fuzz_write_seeds OUTPUT_FOLDER
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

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

  fs::remove_all(scratch);
  return 3;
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
