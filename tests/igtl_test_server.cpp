#include "igtl_test_server.h"

#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlQuaternionTrackingDataMessage.h>
#include <igtlServerSocket.h>
#include <igtlStatusMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>

#include <chrono>
#include <csignal>
#include <cstring>

namespace pivotal::test {

namespace {

using Clock = std::chrono::steady_clock;
constexpr unsigned long kAcceptMs = 5000;  // a client that never comes ends the script

void toMatrix(const Pose& pose, igtl::Matrix4x4& m) {
  igtl::IdentityMatrix(m);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[r][c] = static_cast<float>(pose.linear()(r, c));
    m[r][3] = static_cast<float>(pose.translation()(r));
  }
}

template <class Message>
void stamp(Message& msg, const IgtlStep& step) {
  igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
  ts->SetTime(step.timestamp_s);
  msg->SetTimeStamp(ts);
  msg->SetDeviceName(step.device.c_str());
}

// Packs the step's message into `bytes`.
void pack(const IgtlStep& step, std::vector<unsigned char>& bytes) {
  const auto take = [&](igtl::MessageBase* msg) {
    msg->Pack();
    const auto* p = static_cast<const unsigned char*>(msg->GetPackPointer());
    bytes.assign(p, p + msg->GetPackSize());
  };
  igtl::Matrix4x4 m;
  if (step.kind == IgtlStep::kTdata) {
    igtl::TrackingDataMessage::Pointer msg = igtl::TrackingDataMessage::New();
    stamp(msg, step);
    for (const auto& [name, pose] : step.elements) {
      igtl::TrackingDataElement::Pointer e = igtl::TrackingDataElement::New();
      e->SetName(name.c_str());
      e->SetType(igtl::TrackingDataElement::TYPE_6D);
      toMatrix(pose, m);
      e->SetMatrix(m);
      msg->AddTrackingDataElement(e);
    }
    return take(msg);
  }
  if (step.kind == IgtlStep::kQtdata) {
    igtl::QuaternionTrackingDataMessage::Pointer msg = igtl::QuaternionTrackingDataMessage::New();
    stamp(msg, step);
    for (const auto& [name, pose] : step.elements) {
      igtl::QuaternionTrackingDataElement::Pointer e = igtl::QuaternionTrackingDataElement::New();
      e->SetName(name.c_str());
      e->SetType(igtl::QuaternionTrackingDataElement::TYPE_6D);
      const Eigen::Quaterniond q(pose.linear());
      e->SetQuaternion(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                       static_cast<float>(q.w()));  // scalar LAST
      e->SetPosition(static_cast<float>(pose.translation().x()), static_cast<float>(pose.translation().y()),
                     static_cast<float>(pose.translation().z()));
      msg->AddQuaternionTrackingDataElement(e);
    }
    return take(msg);
  }
  if (step.kind == IgtlStep::kUnknownType) {
    igtl::StatusMessage::Pointer msg = igtl::StatusMessage::New();
    stamp(msg, step);
    msg->SetCode(igtl::StatusMessage::STATUS_OK);
    msg->SetStatusString("fine");
    return take(msg);
  }
  igtl::TransformMessage::Pointer msg = igtl::TransformMessage::New();
  stamp(msg, step);
  toMatrix(step.pose, m);
  msg->SetMatrix(m);
  take(msg);
  if (step.kind == IgtlStep::kBadCrc) bytes[IGTL_HEADER_SIZE + 5] ^= 0x40;
  if (step.kind == IgtlStep::kBadSize || step.kind == IgtlStep::kHugeBody) {
    // Rewrite BODY_SIZE through the library's own header struct.
    igtl_header h;
    std::memcpy(&h, bytes.data(), IGTL_HEADER_SIZE);
    igtl_header_convert_byte_order(&h);
    h.body_size = step.kind == IgtlStep::kBadSize ? 40 : (std::uint64_t{1} << 63) - 16;
    igtl_header_convert_byte_order(&h);
    std::memcpy(bytes.data(), &h, IGTL_HEADER_SIZE);
    bytes.resize(step.kind == IgtlStep::kBadSize ? IGTL_HEADER_SIZE + 40 : IGTL_HEADER_SIZE);
  }
}

// Reads what the client sends (STT_TDATA, ...) for up to `wait_ms`, at most
// `limit` messages, recording their types.
void drain(IgtlTestServer::State& state, igtl::ClientSocket* socket, int wait_ms, int limit) {
  socket->SetReceiveTimeout(wait_ms);
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  for (int n = 0; n < limit; ++n) {
    header->InitPack();
    if (socket->Receive(header->GetPackPointer(), header->GetPackSize()) != header->GetPackSize()) return;
    header->Unpack();
    {
      std::lock_guard<std::mutex> lock(state.mutex);
      state.received.emplace_back(header->GetDeviceType());
    }
    std::vector<char> body(static_cast<std::size_t>(header->GetBodySizeToRead()));
    if (!body.empty() && socket->Receive(body.data(), static_cast<int>(body.size())) != static_cast<int>(body.size()))
      return;
  }
}

igtl::ClientSocket::Pointer acceptClient(IgtlTestServer::State& state, igtl::ServerSocket* server) {
  igtl::ClientSocket::Pointer client = server->WaitForConnection(kAcceptMs);
  if (client.IsNull()) return client;
  ++state.connections;
  drain(state, client, 500, 2);  // the client asks for TDATA and QTDATA first
  return client;
}

void closeClient(IgtlTestServer::State& state, igtl::ClientSocket::Pointer& client) {
  if (client.IsNull()) return;
  // Unread bytes at close() would make the kernel reset the connection and
  // discard data still in flight to the client.
  drain(state, client, 50, 100);
  client->CloseSocket();
  client = nullptr;
}

void serve(IgtlTestServer::State& state, igtl::ServerSocket::Pointer server, const std::vector<IgtlStep>& script,
           int linger_ms) {
  igtl::ClientSocket::Pointer client = acceptClient(state, server);
  const Clock::time_point start = Clock::now();
  std::vector<unsigned char> bytes;
  for (const IgtlStep& step : script) {
    if (client.IsNull()) break;
    if (step.kind == IgtlStep::kPause) {
      std::this_thread::sleep_for(std::chrono::milliseconds(step.pause_ms));
      continue;
    }
    if (step.kind == IgtlStep::kReaccept) {
      closeClient(state, client);
      client = acceptClient(state, server);
      continue;
    }
    pack(step, bytes);
    if (step.at_us > 0) std::this_thread::sleep_until(start + std::chrono::microseconds(step.at_us));
    const auto nowNs = [] {
      return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    };
    const std::int64_t now = nowNs();
    bool gone = false;
    if (step.kind == IgtlStep::kTrickle) {
      for (std::size_t i = 0; i < bytes.size() && !gone; ++i) {
        gone = client->Send(&bytes[i], 1) == 0;
        if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(step.pause_ms));
      }
    } else {
      gone = client->Send(bytes.data(), static_cast<int>(bytes.size())) == 0;
    }
    if (gone) {
      state.client_gone_ns = nowNs();
      break;
    }
    std::lock_guard<std::mutex> lock(state.mutex);
    state.sent_ns.push_back(now);
  }
  // Linger until the client closes (recv gives 0) or the time is up.
  const Clock::time_point end = Clock::now() + std::chrono::milliseconds(linger_ms);
  if (client.IsNotNull()) client->SetReceiveTimeout(50);
  char sink[512];
  while (client.IsNotNull() && Clock::now() < end)
    if (client->Receive(sink, sizeof sink, 0) == 0) break;
  closeClient(state, client);
  server->CloseSocket();
}

}  // namespace

Pose testPose(int i) {
  Pose pose = Pose::Identity();
  const double a = 0.05 * i;
  pose.linear() =
      Eigen::AngleAxisd(0.3 + a, Eigen::Vector3d(1.0, 2.0 + std::sin(a), 3.0).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(100.0 + i, -50.0 + 0.5 * i, -1000.0 - 0.25 * i);
  return pose;
}

IgtlTestServer::IgtlTestServer(std::vector<IgtlStep> script, int start_delay_ms, int linger_ms) {
  std::signal(SIGPIPE, SIG_IGN);  // a client that left must not kill the test
  igtl::ServerSocket::Pointer server = igtl::ServerSocket::New();
  server->CreateServer(0);
  port_ = server->GetServerPort();
  if (start_delay_ms > 0) server->CloseSocket();  // reopened on the same port later
  thread_ = std::thread(
      [state = state_, port = port_, script = std::move(script), start_delay_ms, linger_ms, server]() mutable {
        if (start_delay_ms > 0) {
          std::this_thread::sleep_for(std::chrono::milliseconds(start_delay_ms));
          server = igtl::ServerSocket::New();
          server->CreateServer(port);
        }
        serve(*state, server, script, linger_ms);
      });
}

int unusedPort() {
  igtl::ServerSocket::Pointer server = igtl::ServerSocket::New();
  server->CreateServer(0);
  const int port = server->GetServerPort();
  server->CloseSocket();
  return port;
}

IgtlTestServer::~IgtlTestServer() { join(); }

void IgtlTestServer::join() {
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> IgtlTestServer::received() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->received;
}

std::size_t IgtlTestServer::sent() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->sent_ns.size();
}

std::vector<std::int64_t> IgtlTestServer::sentTimes() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->sent_ns;
}

}  // namespace pivotal::test
