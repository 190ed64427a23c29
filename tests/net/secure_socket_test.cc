// CURVE on loopback PUB/SUB. Ports come from binding tcp://127.0.0.1:*;
// every receive has a bounded timeout. A "receives nothing" check runs beside
// a subscriber with the right key that does receive, so the publisher was
// demonstrably sending while the refused peer was connected.
#include "scanimate/net/secure_socket.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::net {
namespace {

using test_support::InputErrorOf;
using test_support::TempFolder;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

std::string Bound(zmq::socket_t& socket) { return socket.get(zmq::sockopt::last_endpoint); }

zmq::socket_t Subscriber(zmq::context_t& context) {
  zmq::socket_t socket(context, zmq::socket_type::sub);
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::rcvtimeo, 20);
  socket.set(zmq::sockopt::subscribe, "");
  return socket;
}

// A bound on failure only: a passing exchange ends as soon as what it waits
// for has happened (a CURVE handshake and ZAP's answer can take seconds on a
// loaded machine or under a sanitizer).
constexpr std::chrono::seconds kBound(30);

// Publishes a one-frame message every 20 ms, polling the subscribers, until
// `done(received)` says so or kBound passes. Returns how many messages each
// subscriber got.
std::vector<int> Exchange(zmq::socket_t& publisher, std::vector<zmq::socket_t*> subscribers,
                          const std::function<bool(const std::vector<int>&)>& done) {
  std::vector<int> received(subscribers.size(), 0);
  const auto end = Clock::now() + kBound;
  while (Clock::now() < end) {
    publisher.send(zmq::str_buffer("hello"), zmq::send_flags::dontwait);
    for (std::size_t i = 0; i < subscribers.size(); ++i) {
      zmq::message_t message;
      while (subscribers[i]->recv(message, zmq::recv_flags::dontwait)) ++received[i];
    }
    if (done(received)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return received;
}

class CurveTest : public ::testing::Test {
 protected:
  CurveTest()
      : folder_("curve"),
        server_(GenerateKeyPair(folder_ / "server.key")),
        client_(GenerateKeyPair(folder_ / "client.key")),
        stranger_(GenerateKeyPair(folder_ / "stranger.key")) {
    std::filesystem::create_directories(folder_ / "authorised");
    std::filesystem::copy_file(folder_ / "client.key", folder_ / "authorised" / "client.key");
  }
  TempFolder folder_;
  CurveKeyPair server_, client_, stranger_;
  zmq::context_t context_;
};

TEST_F(CurveTest, KeyFilesRoundTripAndTheSecretOneIsPrivate) {
  const CurveKeyPair read = ReadKeyPair(folder_ / "server.key_secret");
  EXPECT_EQ(read.public_key, server_.public_key);
  EXPECT_EQ(read.secret_key, server_.secret_key);
  EXPECT_EQ(ReadPublicKey(folder_ / "server.key"), server_.public_key);
  EXPECT_EQ(server_.public_key.size(), 40u);
  std::ifstream public_file(folder_ / "server.key");
  const std::string text((std::istreambuf_iterator<char>(public_file)), {});
  EXPECT_THAT(text, HasSubstr("public-key = \"" + server_.public_key + "\""));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("secret-key")));
  struct stat info {};
  ASSERT_EQ(::stat((folder_ / "server.key_secret").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  EXPECT_EQ(ReadAuthorisedKeys(folder_ / "authorised"), std::set<std::string>{client_.public_key});
}

TEST_F(CurveTest, BadKeyFilesNameTheFile) {
  EXPECT_THAT(InputErrorOf([&] { ReadPublicKey(folder_ / "missing.key"); }),
              HasSubstr("missing.key"));
  std::ofstream(folder_ / "short.key") << "curve\n    public-key = \"abc\"\n";
  EXPECT_THAT(InputErrorOf([&] { ReadPublicKey(folder_ / "short.key"); }),
              HasSubstr("short.key:2"));
  // A secret file whose public key belongs to someone else.
  std::ofstream(folder_ / "mixed.key_secret")
      << "public-key = \"" << client_.public_key << "\"\nsecret-key = \"" << server_.secret_key
      << "\"\n";
  EXPECT_THAT(InputErrorOf([&] { ReadKeyPair(folder_ / "mixed.key_secret"); }),
              HasSubstr("does not belong"));
  EXPECT_THAT(InputErrorOf([&] { ReadAuthorisedKeys(folder_ / "nowhere"); }), HasSubstr("nowhere"));
}

TEST_F(CurveTest, RightKeysDeliverAndUnknownOrPlainSubscribersGetNothing) {
  CurveAuthenticator authenticator(context_, ReadAuthorisedKeys(folder_ / "authorised"));
  zmq::socket_t publisher(context_, zmq::socket_type::pub);
  publisher.set(zmq::sockopt::linger, 0);
  ConfigureCurveServer(publisher, server_, authenticator);
  publisher.bind("tcp://127.0.0.1:*");
  const std::string endpoint = Bound(publisher);

  zmq::socket_t good = Subscriber(context_);
  ConfigureCurveClient(good, client_, server_.public_key);
  good.connect(endpoint);
  zmq::socket_t unknown = Subscriber(context_);  // a valid key pair, not authorised
  ConfigureCurveClient(unknown, stranger_, server_.public_key);
  unknown.connect(endpoint);
  zmq::socket_t wrong_server = Subscriber(context_);  // authorised, trusts another server key
  ConfigureCurveClient(wrong_server, client_, stranger_.public_key);
  wrong_server.connect(endpoint);
  zmq::socket_t plain = Subscriber(context_);  // no CURVE at all
  plain.connect(endpoint);

  // Until the good subscriber has 5 messages and the unknown key has been
  // refused by ZAP: either may come first.
  const auto received =
      Exchange(publisher, {&good, &unknown, &wrong_server, &plain},
               [&](const auto& got) { return got[0] >= 5 && authenticator.denied() >= 1; });
  EXPECT_GE(received[0], 5);
  EXPECT_EQ(received[1], 0);
  EXPECT_EQ(received[2], 0);
  EXPECT_EQ(received[3], 0);
  EXPECT_GE(authenticator.accepted(), 1u);
  EXPECT_GE(authenticator.denied(), 1u);  // the unknown key reached ZAP and was refused
}

TEST_F(CurveTest, AnEncodedSilhouetteSurvivesTheTripIdentically) {
  CurveAuthenticator authenticator(context_, {});
  SecurityOptions server_options;
  server_options.mode = SecurityMode::kCurve;  // loopback would default to none
  server_options.secret_key_file = folder_ / "server.key_secret";
  server_options.authorised_keys_folder = folder_ / "authorised";
  zmq::socket_t publisher(context_, zmq::socket_type::pub);
  publisher.set(zmq::sockopt::linger, 0);
  EXPECT_EQ(ApplySecurity(publisher, SocketRole::kServer, "tcp://127.0.0.1:*", server_options,
                          &authenticator),
            SecurityMode::kCurve);
  publisher.bind("tcp://127.0.0.1:*");

  SecurityOptions client_options;
  client_options.mode = SecurityMode::kCurve;
  client_options.secret_key_file = folder_ / "client.key_secret";
  client_options.server_public_key_file = folder_ / "server.key";
  zmq::socket_t subscriber = Subscriber(context_);
  subscriber.set(zmq::sockopt::subscribe, "sil");
  ApplySecurity(subscriber, SocketRole::kClient, Bound(publisher), client_options);
  subscriber.connect(Bound(publisher));

  net::SilhouetteMessage message;
  message.envelope.sender = "camhost1";
  message.camera = 2;
  message.camera_name = "cam2";
  message.stamp = {.frame_index = 77, .device_timestamp_ns = 5, .host_timestamp_ns = 6};
  message.mask = cv::Mat(240, 320, CV_8UC1, cv::Scalar(0));
  cv::ellipse(message.mask, {160, 120}, {40, 90}, 0, 0, 360, cv::Scalar(255), -1);
  net::SetPreview(cv::Mat(240, 320, CV_8UC3, cv::Scalar(1, 2, 3)), 160, 75, &message);
  const net::WireMessage encoded = net::EncodeSilhouette(message);

  std::optional<net::SilhouetteMessage> decoded;
  net::DecodeStats stats;
  const auto end = Clock::now() + kBound;
  while (!decoded && Clock::now() < end) {
    net::WireMessage copy = encoded;
    net::SendMessage(publisher, std::move(copy), zmq::send_flags::dontwait);
    net::WireMessage received;
    if (!net::ReceiveMessage(subscriber, &received)) continue;
    EXPECT_EQ(received.frames, encoded.frames);
    net::DecodeError error;
    decoded = net::DecodeSilhouette(net::View(received), &error);
    if (decoded) {
      stats.CountDecoded();
    } else {
      stats.CountDropped(error);
    }
  }
  ASSERT_TRUE(decoded);
  EXPECT_EQ(stats.TotalDropped(), 0u);
  EXPECT_EQ(decoded->camera_name, "cam2");
  EXPECT_EQ(decoded->stamp, message.stamp);
  EXPECT_EQ(cv::countNonZero(decoded->mask != message.mask), 0);
  EXPECT_EQ(decoded->preview_jpeg, message.preview_jpeg);
}

TEST_F(CurveTest, ApplySecurityNamesWhatIsMissing) {
  zmq::socket_t socket(context_, zmq::socket_type::pub);
  SecurityOptions options;  // auto
  EXPECT_EQ(ApplySecurity(socket, SocketRole::kServer, "tcp://127.0.0.1:5555", options),
            SecurityMode::kNone);
  EXPECT_THAT(
      InputErrorOf([&] { ApplySecurity(socket, SocketRole::kServer, "tcp://*:5555", options); }),
      HasSubstr("secret_key_file"));
  options.secret_key_file = folder_ / "server.key_secret";
  EXPECT_THAT(
      InputErrorOf([&] { ApplySecurity(socket, SocketRole::kServer, "tcp://*:5555", options); }),
      HasSubstr("authorised_keys_folder"));
  options.authorised_keys_folder = folder_ / "authorised";
  EXPECT_THAT(
      InputErrorOf([&] { ApplySecurity(socket, SocketRole::kServer, "tcp://*:5555", options); }),
      HasSubstr("CurveAuthenticator"));
  EXPECT_THAT(InputErrorOf([&] {
                ApplySecurity(socket, SocketRole::kClient, "tcp://10.0.0.2:5555", options);
              }),
              HasSubstr("server_public_key_file"));
  options.mode = SecurityMode::kNone;  // an explicit opt-out
  EXPECT_EQ(ApplySecurity(socket, SocketRole::kClient, "tcp://10.0.0.2:5555", options),
            SecurityMode::kNone);
}

TEST(SecurityPolicy, LoopbackEndpoints) {
  for (const char* endpoint :
       {"tcp://127.0.0.1:5555", "tcp://127.1.2.3:1", "tcp://localhost:5555", "tcp://[::1]:5555",
        "ipc:///tmp/scanimate.sock", "inproc://sil", "tcp://10.0.0.1;127.0.0.1:5555"})
    EXPECT_TRUE(EndpointIsLoopback(endpoint)) << endpoint;
  for (const char* endpoint :
       {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://192.168.1.20:5555", "tcp://eth0:5555",
        "tcp://127.0.0.1.evil.com:5555", "tcp://127.0.0:5555", "tcp://[::]:5555",
        "tcp://camhost1:5555", "tcp://127.0.0.1;10.0.0.2:5555", "epgm://eth0;239.1.1.1:5555",
        "tcp://[::1"})
    EXPECT_FALSE(EndpointIsLoopback(endpoint)) << endpoint;
}

TEST(SecurityPolicy, CurveIsTheDefaultOffLoopback) {
  EXPECT_EQ(Resolve("tcp://*:5555", SecurityMode::kAuto), SecurityMode::kCurve);
  EXPECT_EQ(Resolve("tcp://127.0.0.1:5555", SecurityMode::kAuto), SecurityMode::kNone);
  EXPECT_EQ(Resolve("tcp://*:5555", SecurityMode::kNone), SecurityMode::kNone);
  EXPECT_EQ(Resolve("tcp://127.0.0.1:5555", SecurityMode::kCurve), SecurityMode::kCurve);
  EXPECT_EQ(ParseSecurityMode("curve", "k"), SecurityMode::kCurve);
  EXPECT_THAT(InputErrorOf([] { ParseSecurityMode("tls", "publish.security"); }),
              HasSubstr("publish.security"));
}

}  // namespace
}  // namespace scanimate::net
