#pragma once
// CURVE security for the studio's ZeroMQ sockets (docs/protocol.md
// "Security"): key pair files, a ZAP authenticator that admits only listed
// client keys, socket set-up for either side, and the policy that makes
// CURVE the default on every endpoint that is not loopback.
//
// Key files use czmq's certificate layout, so czmq's zcert tools read them:
//   NAME.key         public certificate:  curve / public-key = "<40 Z85 chars>"
//   NAME.key_secret  secret certificate:  public-key and secret-key lines
// (the secret file is written with mode 0600). An authorised-keys folder
// holds one public certificate (*.key) per client allowed to connect.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <string_view>

#include <zmq.hpp>

namespace scanimate::net {

// Z85-encoded CURVE keys, 40 characters each.
struct CurveKeyPair {
  std::string public_key;
  std::string secret_key;
};

// A fresh key pair (zmq_curve_keypair). Throws std::runtime_error if libzmq
// was built without CURVE.
CurveKeyPair GenerateKeyPair();
// Generates a key pair and writes `public_path` (e.g. "camhost1.key") and
// `public_path` + "_secret"; returns it. Throws InputError if a file cannot
// be written.
CurveKeyPair GenerateKeyPair(const std::filesystem::path& public_path);
void WriteKeyPair(const CurveKeyPair& keys, const std::filesystem::path& public_path);

// Readers throw InputError naming the file (and line) when it is missing or
// holds no valid 40-character Z85 key.
std::string ReadPublicKey(const std::filesystem::path& file);        // a .key or .key_secret file
CurveKeyPair ReadKeyPair(const std::filesystem::path& secret_file);  // a .key_secret file
// The public keys of every *.key file in `folder` (not recursive).
std::set<std::string> ReadAuthorisedKeys(const std::filesystem::path& folder);

// A ZAP handler (RFC 27) on one context: binds inproc://zeromq.zap.01 and
// answers every CURVE handshake on that context's server sockets, admitting
// only client public keys in the allowed set; other mechanisms (NULL, PLAIN)
// are denied. Create it before the server sockets accept peers; one per
// context. Destroy it before the context.
class CurveAuthenticator {
 public:
  CurveAuthenticator(zmq::context_t& context, std::set<std::string> allowed_public_keys);
  ~CurveAuthenticator();
  CurveAuthenticator(const CurveAuthenticator&) = delete;
  CurveAuthenticator& operator=(const CurveAuthenticator&) = delete;

  void SetAllowed(std::set<std::string> allowed_public_keys);  // thread-safe
  std::uint64_t accepted() const;                              // handshakes admitted so far
  std::uint64_t denied() const;                                // handshakes refused so far

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The ZAP domain scanimate's server sockets use.
inline constexpr std::string_view kZapDomain = "scanimate";

// Makes `socket` a CURVE server with its key pair; set before bind/connect.
// Its peers are checked by `authenticator`, which must run on the socket's
// context: libzmq 4.3 (without draft APIs) admits every client that knows the
// server's public key when a context has no ZAP handler, so this takes one.
void ConfigureCurveServer(zmq::socket_t& socket, const CurveKeyPair& server_keys,
                          const CurveAuthenticator& authenticator);
// Makes `socket` a CURVE client with its own key pair, trusting only the
// server whose public key is given; set before connect.
void ConfigureCurveClient(zmq::socket_t& socket, const CurveKeyPair& client_keys,
                          const std::string& server_public_key);

enum class SecurityMode {
  kAuto,   // CURVE unless the endpoint is loopback (the default)
  kNone,   // no security: must be configured explicitly
  kCurve,  // CURVE, even on loopback
};
std::string_view ToString(SecurityMode mode);
// Parses "auto", "none" or "curve"; throws InputError naming `key` otherwise.
SecurityMode ParseSecurityMode(std::string_view text, std::string_view key);

// True for endpoints that cannot leave this machine: inproc://, ipc://, and
// tcp:// to 127.0.0.0/8, [::1] or "localhost" (for a connect with a source
// address, "src;dest", the destination counts). A wildcard or interface
// bind ("tcp://*:5555", "tcp://eth0:5555") is not loopback.
bool EndpointIsLoopback(std::string_view endpoint);
// `configured` for `endpoint`: kAuto becomes kCurve unless the endpoint is
// loopback (then kNone); kNone and kCurve stay what they are.
SecurityMode Resolve(std::string_view endpoint, SecurityMode configured);

// A socket's security settings, as a daemon's config gives them.
struct SecurityOptions {
  SecurityMode mode = SecurityMode::kAuto;
  std::filesystem::path secret_key_file;         // own key pair (NAME.key_secret); needed for CURVE
  std::filesystem::path server_public_key_file;  // client side: the server's NAME.key
  std::filesystem::path authorised_keys_folder;  // server side: clients' *.key files
  bool IsValid(std::string* why) const;          // files named where CURVE could need them
};

enum class SocketRole { kServer, kClient };

// Resolves the mode for `endpoint` and, for CURVE, reads the key files and
// configures `socket` as `role` (a server also needs `authenticator`, whose
// allowed set it replaces with the authorised keys folder's). Returns the
// mode used (kNone or kCurve). Throws InputError naming the missing setting
// or unreadable file.
SecurityMode ApplySecurity(zmq::socket_t& socket, SocketRole role, std::string_view endpoint,
                           const SecurityOptions& options,
                           CurveAuthenticator* authenticator = nullptr);

}  // namespace scanimate::net
