#pragma once
// The correspondence page's server (`scanimate correspond`, docs/correspond.md):
// the page's files and a small HTTP API over the template, the scan and the
// correspondences file, on loopback unless told otherwise.
#include <filesystem>
#include <memory>
#include <string>

namespace scanimate::correspond {

struct ServerOptions {
  std::filesystem::path template_folder;  // a session or a tracker output
  std::filesystem::path scan_file;
  std::filesystem::path correspondences_file;  // read when it exists, saved to
  std::filesystem::path web_root;              // the built page (index.html, app.js)
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port
};

class Server {
 public:
  // Loads the meshes and the correspondences file (when it exists). Throws
  // InputError naming the file at fault.
  explicit Server(const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds the socket; returns the port (the chosen one for port 0). Throws
  // InputError when the address cannot be bound.
  int Bind();
  // Serves until Stop() (from another thread or a signal thread).
  void Run();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::correspond
