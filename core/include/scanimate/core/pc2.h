#pragma once
// PC2 point caches (Blender's Mesh Cache modifier, 3ds Max): a 32-byte header
// ("POINTCACHE2\0", int32 version 1, int32 points, float32 start frame,
// float32 sample rate, int32 samples) then float32 x y z per point per sample,
// little-endian.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include "scanimate/core/mesh.h"

namespace scanimate {

struct PointCache {
  int num_points = 0;
  float start_frame = 0;
  float sample_rate = 1;
  std::vector<Vertices> frames;  // each num_points by 3
};

// Throws InputError naming the file when the header is foreign or the size
// does not match the header.
PointCache ReadPc2(const std::filesystem::path& path);

// Streams frames to a temporary file beside `path`; Finish() fixes the sample
// count in the header and renames it into place. Destroyed unfinished, it
// removes the temporary file: a PC2 under the final name is always complete.
class Pc2Writer {
 public:
  Pc2Writer(const std::filesystem::path& path, int num_points, float start_frame = 0,
            float sample_rate = 1);
  ~Pc2Writer();
  Pc2Writer(const Pc2Writer&) = delete;
  Pc2Writer& operator=(const Pc2Writer&) = delete;

  void Append(const Vertices& V);  // V: num_points by 3
  void Finish();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_path_;
  std::ofstream out_;
  int num_points_;
  std::int32_t num_samples_ = 0;
  bool finished_ = false;
};

}  // namespace scanimate
