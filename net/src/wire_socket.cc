#include "scanimate/net/wire_socket.h"

#include <memory>
#include <utility>

namespace scanimate::net {
namespace {

// Hands a frame's buffer to ZeroMQ, which frees it once sent.
zmq::message_t ZeroCopy(Bytes&& frame) {
  if (frame.empty()) return zmq::message_t();
  auto* owned = new Bytes(std::move(frame));
  return zmq::message_t(
      owned->data(), owned->size(), [](void*, void* hint) { delete static_cast<Bytes*>(hint); },
      owned);
}

}  // namespace

bool SendMessage(zmq::socket_t& socket, WireMessage&& message, zmq::send_flags flags) {
  const std::size_t count = message.frames.size();
  zmq::message_t topic(message.topic.data(), message.topic.size());
  const zmq::send_flags more = flags | zmq::send_flags::sndmore;
  if (!socket.send(std::move(topic), count > 0 ? more : flags)) return false;
  for (std::size_t i = 0; i < count; ++i) {
    // Once the first frame is queued, the rest of a multipart message goes
    // out atomically with it: these sends do not block.
    (void)socket.send(ZeroCopy(std::move(message.frames[i])), i + 1 < count ? more : flags);
  }
  message.frames.clear();
  return true;
}

bool ReceiveMessage(zmq::socket_t& socket, WireMessage* message, zmq::recv_flags flags) {
  zmq::message_t part;
  if (!socket.recv(part, flags)) return false;
  message->topic.assign(static_cast<const char*>(part.data()), part.size());
  message->frames.clear();
  while (part.more()) {
    if (!socket.recv(part, zmq::recv_flags::none)) return false;
    const auto* data = static_cast<const std::uint8_t*>(part.data());
    message->frames.emplace_back(data, data + part.size());
  }
  return true;
}

}  // namespace scanimate::net
