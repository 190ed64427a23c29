#pragma once
// What every daemon does with its sockets beside sending messages: check the
// endpoints its config names before ZeroMQ sees them, and answer requests on
// its control socket (docs/acquire.md "Control socket", docs/track.md).
#include <functional>
#include <string>
#include <string_view>

#include <zmq.hpp>

namespace scanimate::net {

// True for an endpoint as a daemon's config may give it: tcp://IP:PORT (IP:
// IPv4, [IPv6] or *; PORT 1..65535, or * for one the system picks when
// `bind`), ipc://PATH or inproc://NAME. Checked here because ZeroMQ takes
// port 99999 modulo 65536, port 0 or -1 as "any", and a host name as a
// network interface ("No such device"). Otherwise false with `why` saying
// what is wrong, quoting the endpoint.
bool IsValidEndpoint(std::string_view endpoint, bool bind, std::string* why);

// Answers up to `max_requests` requests waiting on a ROUTER `control` socket
// (REQ or DEALER clients, each under its own envelope), never blocking:
// `answer(body)` gives the reply to a request's body. A message without a
// body is dropped, so garbage on the port never stalls the next request.
void AnswerControlRequests(zmq::socket_t& control,
                           const std::function<std::string(const std::string&)>& answer,
                           int max_requests = 16);

// The reply to a request a daemon does not know: {"error": "unknown request
// '<its first 40 characters>' (the request is: status)"}.
std::string UnknownRequestReply(const std::string& request);

}  // namespace scanimate::net
