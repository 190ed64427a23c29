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
  // Reads the meshes. A template or scan that does not read does not stop
  // the server: load_error() says why, every API request answers 422 with
  // that reason (the page shows it in its error banner) and reads the files
  // again, so a fixed file is taken when the page is reloaded. A bad
  // correspondences file is answered the same way by GET
  // /api/correspondences (saving replaces it).
  explicit Server(const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds the socket; returns the port (the chosen one for port 0). Throws
  // InputError when the address cannot be bound.
  int Bind();
  // Why the meshes did not read (empty once they did).
  std::string load_error() const;
  // Serves until Stop() (from another thread or a signal thread).
  void Run();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanimate::correspond
