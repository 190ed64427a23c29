#include "scanimate/net/daemon_sockets.h"

#include <charconv>
#include <cstring>
#include <vector>

namespace scanimate::net {
namespace {

bool IsIpv4(std::string_view host) {
  int parts = 0;
  while (true) {
    std::size_t digits = 0;
    int value = 0;
    while (digits < host.size() && host[digits] >= '0' && host[digits] <= '9' && digits < 4)
      value = value * 10 + (host[digits++] - '0');
    if (digits == 0 || digits > 3 || value > 255) return false;
    ++parts;
    host.remove_prefix(digits);
    if (host.empty()) return parts == 4;
    if (host.front() != '.') return false;
    host.remove_prefix(1);
  }
}

}  // namespace

bool IsValidEndpoint(std::string_view endpoint, bool bind, std::string* why) {
  // Built by append: GCC 12 warns falsely on "'" + string + "'" at -O3.
  std::string quoted = "'";
  quoted.append(endpoint);
  quoted.push_back('\'');
  auto fail = [why](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  for (std::string_view scheme : {"ipc://", "inproc://"}) {
    if (endpoint.starts_with(scheme)) {
      if (endpoint.size() == scheme.size()) return fail(quoted + " names no address");
      return true;
    }
  }
  constexpr std::string_view kTcp = "tcp://";
  if (!endpoint.starts_with(kTcp)) {
    return fail(quoted +
                " is not an endpoint (expected tcp://IP:PORT, ipc://PATH or inproc://NAME)");
  }
  const std::string_view address = endpoint.substr(kTcp.size());
  const std::size_t colon = address.rfind(':');
  const std::string_view host =
      colon == std::string_view::npos ? address : address.substr(0, colon);
  if (host.empty()) return fail(quoted + " names no host (tcp://IP:PORT)");
  const bool ipv6 = host.size() > 2 && host.front() == '[' && host.back() == ']';
  if ((host != "*" || !bind) && !ipv6 && !IsIpv4(host)) {
    return fail(
        quoted + ": the host '" + std::string(host) + "' must be an IP address" +
        (bind ? " (127.0.0.1 for loopback) or * (every interface)" : " (127.0.0.1 for loopback)"));
  }
  if (colon == std::string_view::npos) return fail(quoted + " names no port (tcp://IP:PORT)");
  const std::string_view port = address.substr(colon + 1);
  if (port == "*" && bind) return true;
  int value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (ec != std::errc() || end != port.data() + port.size() || value < 1 || value > 65535) {
    return fail(quoted + ": the port must be in 1..65535" +
                (bind ? " (or * for one the system picks)" : "") + ", not '" + std::string(port) +
                "'");
  }
  return true;
}

void AnswerControlRequests(zmq::socket_t& control,
                           const std::function<std::string(const std::string&)>& answer,
                           int max_requests) {
  for (int answered = 0; answered < max_requests; ++answered) {
    std::vector<zmq::message_t> frames;
    zmq::message_t part;
    if (!control.recv(part, zmq::recv_flags::dontwait)) return;
    frames.push_back(std::move(part));
    while (frames.back().more()) {
      if (!control.recv(part, zmq::recv_flags::none)) return;
      frames.push_back(std::move(part));
    }
    // [identity, "", body] from REQ; [identity, body] from a DEALER without
    // the empty delimiter.
    std::size_t body = 1;
    while (body < frames.size() && frames[body].size() > 0) ++body;
    body = body < frames.size() ? body + 1 : 1;
    if (body >= frames.size()) continue;
    const std::string reply = answer(frames[body].to_string());
    for (std::size_t i = 0; i < body; ++i)
      control.send(std::move(frames[i]), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    control.send(zmq::buffer(reply), zmq::send_flags::dontwait);
  }
}

std::string UnknownRequestReply(const std::string& request) {
  // Printable ASCII only, so the JSON needs no escapes beyond these two.
  std::string shown;
  for (char c : request.substr(0, 40)) {
    if (c < 32 || c > 126) c = '?';
    if (c == '"' || c == '\\') shown += '\\';
    shown += c;
  }
  return "{\"error\":\"unknown request '" + shown + (request.size() > 40 ? "...'" : "'") +
         " (the request is: status)\"}";
}

}  // namespace scanimate::net
