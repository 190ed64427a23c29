#pragma once
// Rewrites a recorded session in place as session format 1 (a PNG file per
// frame, docs/sessions.md), for tests that damage one frame's file: format 1
// still reads, and its files name one frame each.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"

namespace scanimate::test_support {

inline void RewriteAsFormatOne(const std::filesystem::path& session) {
  namespace fs = std::filesystem;
  const SessionReader reader(session);
  if (reader.info().format_version == 1) return;
  for (int c = 0; c < reader.num_cameras(); ++c) {
    const fs::path camera = session / reader.info().cameras[c];
    fs::create_directories(camera / "frames");
    if (reader.info().has_masks) fs::create_directories(camera / "masks");
    std::ofstream timestamps(camera / "timestamps.csv.new");
    timestamps << "frame_index,device_timestamp_ns,host_timestamp_ns\n";
    for (std::size_t k = 0; k < reader.frames(c).size(); ++k) {
      const FrameStamp& stamp = reader.frames(c)[k];
      char name[32];
      std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(stamp.frame_index));
      WriteImageFile(camera / "frames" / name, reader.ReadFrame(c, k));
      if (reader.info().has_masks) WriteImageFile(camera / "masks" / name, reader.ReadMask(c, k));
      const fs::path truth = session / "groundtruth" / "masks" / reader.info().cameras[c];
      if (fs::exists(truth / "index.csv")) {
        WriteImageFile(truth / name, reader.ReadGroundTruthMask(c, stamp.frame_index));
      }
      timestamps << stamp.frame_index << "," << stamp.device_timestamp_ns << ","
                 << stamp.host_timestamp_ns << "\n";
    }
    timestamps.close();
    fs::rename(camera / "timestamps.csv.new", camera / "timestamps.csv");
    for (const auto& entry : fs::directory_iterator(camera)) {
      if (entry.path().extension() == ".zst") fs::remove(entry.path());
    }
    const fs::path truth = session / "groundtruth" / "masks" / reader.info().cameras[c];
    fs::remove(truth / "index.csv");
    fs::remove(truth / "masks-000000.zst");
  }
  std::stringstream yaml;
  yaml << std::ifstream(session / "session.yaml").rdbuf();
  std::string text = yaml.str();
  const std::size_t at = text.find("format_version: 2");
  if (at != std::string::npos) text.replace(at, 17, "format_version: 1");
  std::ofstream(session / "session.yaml", std::ios::trunc) << text;
}

}  // namespace scanimate::test_support
