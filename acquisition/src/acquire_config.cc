// acquire.yaml (docs/acquire.md): read and checked at start-up, apart from
// the daemon, so that a fuzz target (tests/fuzz/fuzz_acquire_config.cc) can
// drive it alone.
#include "scanimate/acquisition/acquire_config.h"

#include <set>
#include <string_view>

#include "scanimate/core/config.h"
#include "scanimate/core/error.h"
#include "scanimate/net/daemon_sockets.h"

namespace scanimate::acquisition {
namespace fs = std::filesystem;
namespace {

// A bind endpoint, checked by the rule every daemon follows
// (net::IsValidEndpoint).
std::string ReadEndpoint(const ConfigNode& root, const std::string& key,
                         const std::string& fallback) {
  const std::string endpoint = root.String(key, fallback);
  std::string why;
  if (net::IsValidEndpoint(endpoint, /*bind=*/true, &why)) return endpoint;
  if (root[key].defined()) root[key].Fail(why);
  throw InputError(root.file().string() + ": " + key + ": " + why);
}

AcquireCameraConfig ReadCamera(const ConfigNode& node, int index) {
  node.CheckKeys({"name", "uri", "rig_index", "background", "exposure_us", "gain_db", "frame_rate",
                  "width", "height", "pixel_format", "trigger", "trigger_line", "ptp", "debayer",
                  "packet_resend"});
  AcquireCameraConfig camera;
  camera.name = node.Required("name").AsString();
  if (camera.name.empty()) node["name"].Fail("empty (the camera's name in the rig's calibration)");
  camera.uri = node.Required("uri").AsString();
  try {
    (void)ParseCameraUri(camera.uri);  // the form only; the camera is opened at start
  } catch (const InputError& error) {
    node["uri"].Fail(error.what());
  }
  camera.rig_index = static_cast<int>(node.Integer("rig_index", index, 0, 255));
  camera.background = node.Path("background");
  if (camera.background.empty())
    node.FailKey("background", "missing (the empty studio plate, PNG)");
  CameraSettings& s = camera.settings;
  s.exposure_us = node.OptionalNumber("exposure_us", 1e-3, 1e8);
  s.gain_db = node.OptionalNumber("gain_db", -60, 60);
  s.frame_rate = node.OptionalNumber("frame_rate", 1e-3, 10000);
  if (node.Has("width")) s.width = static_cast<int>(node.Integer("width", 0, 1, 16384));
  if (node.Has("height")) s.height = static_cast<int>(node.Integer("height", 0, 1, 16384));
  s.pixel_format = node.String("pixel_format", s.pixel_format);
  if (node.Has("trigger")) {
    s.trigger = ParseChoice<TriggerMode>(node["trigger"], {{"free_run", TriggerMode::kFreeRun},
                                                           {"hardware", TriggerMode::kHardware},
                                                           {"software", TriggerMode::kSoftware}});
  }
  s.trigger_line = node.String("trigger_line", s.trigger_line);
  s.ptp = node.Bool("ptp", s.ptp);
  s.debayer = node.Bool("debayer", true);
  if (!s.debayer) node["debayer"].Fail("silhouettes need colour frames: must be true");
  s.packet_resend = node.Bool("packet_resend", s.packet_resend);
  std::string why;
  if (!s.IsValid(&why)) node.Fail(why);
  return camera;
}

}  // namespace

AcquireConfig ReadAcquireConfig(const fs::path& file) {
  const ConfigNode root = LoadConfig(file);
  root.CheckKeys({"host", "publish", "control", "security", "silhouette", "preview",
                  "watchdog_interval_s", "cameras"});
  AcquireConfig config;
  config.source = file;
  config.host = root.String("host", config.host);
  config.publish = ReadEndpoint(root, "publish", config.publish);
  config.control = ReadEndpoint(root, "control", config.control);
  // Two wildcard ports ("tcp://127.0.0.1:*") are two ports the system picks.
  const bool wildcard_port = config.publish.size() > 2 && config.publish.ends_with(":*");
  if (config.publish == config.control && !wildcard_port)
    root["control"].Fail("the same endpoint as publish");
  const ConfigNode security = root["security"];
  if (security.defined()) {
    security.CheckKeys({"mode", "secret_key", "authorised_keys"});
    if (security.Has("mode")) {
      config.security.mode =
          ParseChoice<net::SecurityMode>(security["mode"], {{"auto", net::SecurityMode::kAuto},
                                                            {"none", net::SecurityMode::kNone},
                                                            {"curve", net::SecurityMode::kCurve}});
    }
    config.security.secret_key_file = security.Path("secret_key");
    config.security.authorised_keys_folder = security.Path("authorised_keys");
  }
  // Both sockets are servers: CURVE needs our key pair and the clients' keys.
  // Named by their keys in this file (net's messages name SecurityOptions).
  for (const std::string& endpoint : {config.publish, config.control}) {
    if (net::Resolve(endpoint, config.security.mode) != net::SecurityMode::kCurve) continue;
    const std::string reason =
        config.security.mode == net::SecurityMode::kCurve
            ? "needed for security.mode curve"
            : "needed: " + endpoint +
                  " is not loopback, so CURVE is on (set security.mode: none to opt out)";
    if (config.security.secret_key_file.empty()) security.FailKey("secret_key", reason);
    if (config.security.authorised_keys_folder.empty()) security.FailKey("authorised_keys", reason);
  }
  if (const ConfigNode silhouette = root["silhouette"]; silhouette.defined()) {
    silhouette.CheckKeys({"method", "mask_encoding"});
    if (silhouette.Has("method")) {
      config.silhouette.method = ParseChoice<SilhouetteMethod>(
          silhouette["method"], {{"chromaticity", SilhouetteMethod::kChromaticity},
                                 {"mog2", SilhouetteMethod::kMog2},
                                 {"knn", SilhouetteMethod::kKnn}});
    }
    if (silhouette.Has("mask_encoding")) {
      config.mask_encoding = ParseChoice<net::MaskEncoding>(
          silhouette["mask_encoding"],
          {{"rle", net::MaskEncoding::kRle}, {"png", net::MaskEncoding::kPng}});
    }
  }
  if (const ConfigNode preview = root["preview"]; preview.defined()) {
    preview.CheckKeys({"max_side", "quality"});
    config.preview_max_side = static_cast<int>(preview.Integer("max_side", 0, 0, 4096));
    config.preview_quality = static_cast<int>(preview.Integer("quality", 75, 1, 100));
  }
  config.watchdog_interval_s =
      root.Number("watchdog_interval_s", config.watchdog_interval_s, 0.01, 3599);
  const ConfigNode cameras = root["cameras"];
  if (!cameras.defined()) root.FailKey("cameras", "missing (a list of the cameras of this host)");
  if (!cameras.IsSequence() || cameras.size() == 0) cameras.Fail("expected a non-empty list");
  std::set<std::string> names;
  std::set<int> indices;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    AcquireCameraConfig camera = ReadCamera(cameras[i], static_cast<int>(i));
    if (!names.insert(camera.name).second)
      cameras[i]["name"].Fail("'" + camera.name + "' appears twice");
    if (!indices.insert(camera.rig_index).second)
      cameras[i]["rig_index"].Fail(std::to_string(camera.rig_index) + " appears twice");
    config.cameras.push_back(std::move(camera));
  }
  std::string why;
  if (!config.silhouette.IsValid(&why)) root["silhouette"].Fail(why);
  return config;
}

}  // namespace scanimate::acquisition
