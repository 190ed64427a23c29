#pragma once
// acquire.yaml, the acquire daemon's config (docs/acquire.md): what it
// holds and its reader. The daemon itself is acquire.h.
#include <filesystem>
#include <string>
#include <vector>

#include "scanimate/acquisition/camera.h"
#include "scanimate/acquisition/silhouette.h"
#include "scanimate/net/secure_socket.h"
#include "scanimate/net/wire.h"

namespace scanimate::acquisition {

struct AcquireCameraConfig {
  std::string name;                  // as in the rig's calibration ("cam0")
  std::string uri;                   // camera backend URI (docs/cameras.md)
  int rig_index = 0;                 // camera index in the rig (wire messages carry it)
  CameraSettings settings;           // exposure, gain, trigger, ...
  std::filesystem::path background;  // the empty studio seen by this camera (PNG)
};

struct AcquireConfig {
  std::filesystem::path source;                  // the file it was read from (for messages)
  std::string host = "capture";                  // sender name in every message
  std::string publish = "tcp://127.0.0.1:5550";  // PUB endpoint of `sil` messages (bound)
  std::string control = "tcp://127.0.0.1:5551";  // control endpoint answering "status" (bound)
  net::SecurityOptions security;  // CURVE (required unless both endpoints are loopback)
  SilhouetteOptions silhouette;
  net::MaskEncoding mask_encoding = net::kDefaultMaskEncoding;
  int preview_max_side = 0;  // downscaled colour JPEG per message; 0: none
  int preview_quality = 75;
  double watchdog_interval_s = 5.0;  // how often the daemon says it is alive
  std::vector<AcquireCameraConfig> cameras;
};

// Reads acquire.yaml (docs/acquire.md). Throws InputError naming the file,
// the key (e.g. "cameras[2].uri") and its line for anything missing, unknown
// or out of range.
AcquireConfig ReadAcquireConfig(const std::filesystem::path& file);

}  // namespace scanimate::acquisition
