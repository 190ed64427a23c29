#pragma once
// Wire messages (net/wire.h) on ZeroMQ sockets: one multipart message,
// [topic] [header] [payload ...], payloads handed to ZeroMQ without a copy.
#include <zmq.hpp>

#include "scanimate/net/wire.h"

namespace scanimate::net {

// Sends `message` as one multipart message; its frames move into ZeroMQ
// (zero-copy). Returns false if the socket would block (ZMQ_DONTWAIT given or
// a send timeout) before the first frame; throws zmq::error_t on socket errors.
bool SendMessage(zmq::socket_t& socket, WireMessage&& message,
                 zmq::send_flags flags = zmq::send_flags::none);

// Receives one multipart message into `message` (topic, then frames).
// Returns false on a receive timeout (ZMQ_RCVTIMEO) or with ZMQ_DONTWAIT and
// nothing queued.
bool ReceiveMessage(zmq::socket_t& socket, WireMessage* message,
                    zmq::recv_flags flags = zmq::recv_flags::none);

}  // namespace scanimate::net
