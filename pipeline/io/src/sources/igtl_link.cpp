#include "igtl_link.h"

#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlQuaternionTrackingDataMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>
#include <igtl_qtdata.h>
#include <igtl_tdata.h>
#include <igtl_transform.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <vector>

namespace pivotal::io::detail {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kSliceMs = 50;  // longest wait inside a message between looks at the stop flag

// The library's client socket, with its descriptor in reach: messages are
// read with poll() and non-blocking recv() so that what is already in the
// socket is read before any wait is declared over (its Receive blocks on a
// receive timeout, which a SIGSTOP/SIGCONT ends with EINTR).
class PivotalSocket : public igtl::ClientSocket {
 public:
  using Self = PivotalSocket;
  using Superclass = igtl::ClientSocket;
  using Pointer = igtl::SmartPointer<Self>;
  using ConstPointer = igtl::SmartPointer<const Self>;
  igtlTypeMacro(PivotalSocket, igtl::ClientSocket);
  igtlNewMacro(PivotalSocket);
  [[nodiscard]] int descriptor() const { return m_SocketDescriptor; }

 protected:
  PivotalSocket() = default;
  ~PivotalSocket() override = default;
};

std::string fixedString(const char* text, std::size_t size) { return std::string(text, strnlen(text, size)); }

// igtl::Matrix4x4 is row-major [row][column]; translation in column 3 (mm).
Pose poseFromMatrix(const igtl::Matrix4x4& m) {
  Pose pose = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.linear()(r, c) = static_cast<double>(m[r][c]);
    pose.translation()(r) = static_cast<double>(m[r][3]);
  }
  return pose;
}

// ConnectToServer prints every failed attempt to std::cerr (its error macro
// is unconditional); while a server is retried that would flood the
// terminal, so the output is swallowed and pivotal reports once, itself.
class QuietCerr {
 public:
  QuietCerr() : old_(std::cerr.rdbuf(sink_.rdbuf())) {}
  ~QuietCerr() { std::cerr.rdbuf(old_); }
  QuietCerr(const QuietCerr&) = delete;
  QuietCerr& operator=(const QuietCerr&) = delete;

 private:
  std::ostringstream sink_;
  std::streambuf* old_;
};

}  // namespace

HeaderCheck checkHeader(const unsigned char* raw, IgtlCounts& counts) {
  static_assert(kIgtlHeaderBytes == IGTL_HEADER_SIZE, "OpenIGTLink v1 header size");
  ++counts.messages;
  HeaderCheck c;
  // The library keeps BODY_SIZE in an int (a size near 2^63 would wrap), so
  // the size is checked on our own byte-swapped copy of the header first.
  igtl_header h;
  std::memcpy(&h, raw, IGTL_HEADER_SIZE);
  igtl_header_convert_byte_order(&h);
  c.body_size = h.body_size;
  if (c.body_size > kMaxBodyBytes) {
    ++counts.bad_size;
    c.why = "body size " + std::to_string(c.body_size) + " bytes is impossible (cap 16 MiB): resynchronizing";
    c.action = HeaderCheck::kResync;
    return c;
  }
  const std::string type = fixedString(h.name, IGTL_HEADER_TYPE_SIZE);
  c.action = HeaderCheck::kSkip;
  if (h.version != IGTL_HEADER_VERSION) {
    ++counts.bad_header;
    c.why = "header version " + std::to_string(h.version) + " (only 1 is read)";
    return c;
  }
  const bool is_transform = type == "TRANSFORM", is_tdata = type == "TDATA", is_qtdata = type == "QTDATA";
  if (!is_transform && !is_tdata && !is_qtdata) {
    ++counts.unknown_type;
    c.why = "message type '" + type + "' is not read";
    return c;
  }
  // The library's UnpackBody reads a fixed layout: a body of another size
  // would make it read past the buffer.
  const bool size_ok = is_transform ? c.body_size == IGTL_TRANSFORM_SIZE
                       : is_tdata   ? c.body_size % IGTL_TDATA_ELEMENT_SIZE == 0
                                    : c.body_size % IGTL_QTDATA_ELEMENT_SIZE == 0;
  if (!size_ok) {
    ++counts.bad_size;
    c.why = type + " body of " + std::to_string(c.body_size) + " bytes";
    return c;
  }
  c.action = HeaderCheck::kDecode;
  return c;
}

struct IgtlDecoder::Impl {
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  igtl::TransformMessage::Pointer transform = igtl::TransformMessage::New();
  igtl::TrackingDataMessage::Pointer tdata = igtl::TrackingDataMessage::New();
  igtl::QuaternionTrackingDataMessage::Pointer qtdata = igtl::QuaternionTrackingDataMessage::New();
  igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();

  // Copies the body into `message` (prepared from the header) and checks its CRC.
  template <class Message>
  bool body(Message& message, const unsigned char* bytes, std::uint64_t size) {
    message->SetMessageHeader(header);
    message->AllocatePack();
    if (size > 0) std::memcpy(message->GetPackBodyPointer(), bytes, size);
    return (message->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) != 0;
  }
};

IgtlDecoder::IgtlDecoder() : impl_(std::make_unique<Impl>()) {}
IgtlDecoder::~IgtlDecoder() = default;

ReadResult IgtlDecoder::decode(const unsigned char* raw, const unsigned char* bytes, std::uint64_t size,
                               IgtlMessage& message, IgtlCounts& counts, std::string& why) {
  Impl& d = *impl_;
  d.header->InitPack();
  std::memcpy(d.header->GetPackPointer(), raw, IGTL_HEADER_SIZE);
  d.header->Unpack();
  igtl_header h;
  std::memcpy(&h, raw, IGTL_HEADER_SIZE);
  igtl_header_convert_byte_order(&h);
  const std::string type = fixedString(h.name, IGTL_HEADER_TYPE_SIZE);
  const bool is_transform = type == "TRANSFORM", is_tdata = type == "TDATA";
  message.type = type;
  message.device = fixedString(h.device_name, IGTL_HEADER_NAME_SIZE);
  message.is_list = !is_transform;
  message.poses.clear();
  d.header->GetTimeStamp(d.stamp);
  message.timestamp_s = d.stamp->GetTimeStamp();
  const bool crc_ok = is_transform ? d.body(d.transform, bytes, size)
                      : is_tdata   ? d.body(d.tdata, bytes, size)
                                   : d.body(d.qtdata, bytes, size);
  if (!crc_ok) {
    ++counts.bad_crc;
    why = "CRC mismatch";
    return ReadResult::kSkipped;
  }
  igtl::Matrix4x4 m;
  if (is_transform) {
    d.transform->GetMatrix(m);
    message.poses.push_back({message.device, poseFromMatrix(m), PoseStatus::kOk});
  } else if (is_tdata) {
    igtl::TrackingDataElement::Pointer e;
    for (int i = 0; i < d.tdata->GetNumberOfTrackingDataElements(); ++i) {
      d.tdata->GetTrackingDataElement(i, e);
      e->GetMatrix(m);
      message.poses.push_back({fixedString(e->GetName(), IGTL_TDATA_LEN_NAME), poseFromMatrix(m), PoseStatus::kOk});
    }
  } else {
    igtl::QuaternionTrackingDataElement::Pointer e;
    for (int i = 0; i < d.qtdata->GetNumberOfQuaternionTrackingDataElements(); ++i) {
      d.qtdata->GetQuaternionTrackingDataElement(i, e);
      float q[4];  // qx qy qz w: scalar LAST (FORMATS.md)
      float p[3];
      e->GetQuaternion(q);
      e->GetPosition(p);
      IgtlPose pose{fixedString(e->GetName(), IGTL_QTDATA_LEN_NAME), Pose::Identity(), PoseStatus::kOk};
      Eigen::Matrix3d rotation;
      pose.status = rotationFromQuaternion(static_cast<double>(q[3]), static_cast<double>(q[0]),
                                           static_cast<double>(q[1]), static_cast<double>(q[2]), rotation);
      if (pose.status == PoseStatus::kOk) pose.tracker_from_tool.linear() = rotation;
      pose.tracker_from_tool.translation() =
          Eigen::Vector3d(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]));
      message.poses.push_back(pose);
    }
  }
  // float32 rotations are off orthonormal by up to ~1e-3 (DESIGN.md).
  for (IgtlPose& pose : message.poses) {
    if (pose.status == PoseStatus::kOk) pose.status = sanitizePose(pose.tracker_from_tool);
    if (pose.status != PoseStatus::kOk) ++counts.bad_pose;
  }
  return ReadResult::kMessage;
}

struct IgtlLink::Impl {
  PivotalSocket::Pointer socket;
  IgtlDecoder decoder;
  unsigned char header[IGTL_HEADER_SIZE] = {};
  std::vector<unsigned char> body;  // reused; at most kMaxBodyBytes (checked before it grows)
  std::uint64_t bytes_read = 0;     // over every connection

  enum class Got { kDone, kClosed, kError, kStalled, kStopped };

  // Waits up to `ms` for bytes (or a close) on the socket. An interrupted
  // wait (a signal; SIGCONT after SIGSTOP) looks once more without waiting,
  // so that it never reads as "nothing there" while bytes are.
  [[nodiscard]] bool readable(int ms) const {
    pollfd p{socket->descriptor(), POLLIN, 0};
    int r = ::poll(&p, 1, ms);
    if (r < 0) r = ::poll(&p, 1, 0);
    return r > 0;
  }

  // Reads exactly `size` bytes by `deadline`. Whatever the socket holds is
  // read before the deadline or the stop flag is looked at.
  Got receive(unsigned char* data, std::uint64_t size, Clock::time_point deadline, const std::atomic<bool>* stop,
              std::uint64_t& received) {
    std::uint64_t have = 0;
    while (have < size) {
      const ssize_t n = ::recv(socket->descriptor(), data + have, static_cast<std::size_t>(size - have), MSG_DONTWAIT);
      if (n > 0) {
        have += static_cast<std::uint64_t>(n);
        received += static_cast<std::uint64_t>(n);
        bytes_read += static_cast<std::uint64_t>(n);
        continue;
      }
      if (n == 0) return Got::kClosed;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return Got::kError;
      if (stop != nullptr && stop->load()) return Got::kStopped;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return Got::kStalled;
      (void)readable(static_cast<int>(std::min<long long>(left, kSliceMs)));
    }
    return Got::kDone;
  }

  // Discards a body (not the library's Skip(): it loops forever on a closed
  // connection).
  Got skip(std::uint64_t size, Clock::time_point deadline, const std::atomic<bool>* stop, std::uint64_t& received) {
    unsigned char buffer[4096];
    while (size > 0) {
      const std::uint64_t chunk = std::min<std::uint64_t>(size, sizeof buffer);
      const Got got = receive(buffer, chunk, deadline, stop, received);
      if (got != Got::kDone) return got;
      size -= chunk;
    }
    return Got::kDone;
  }
};

namespace {

// What the user reads when a message did not complete: how long, and how much of it came.
std::string stallText(Clock::duration allowed, std::uint64_t received, std::uint64_t expected,
                      const std::string& what) {
  char text[256];
  std::snprintf(text, sizeof text,
                "a message was not complete %.1f s after its first byte: %llu of the %llu bytes of %s received (the "
                "server sends too slowly or stalled)",
                std::chrono::duration<double>(allowed).count(), static_cast<unsigned long long>(received),
                static_cast<unsigned long long>(expected), what.c_str());
  return text;
}

}  // namespace

IgtlLink::IgtlLink() : impl_(std::make_unique<Impl>()) {}
IgtlLink::~IgtlLink() { close(); }

bool IgtlLink::connect(const std::string& host, int port) {
  close();
  impl_->socket = PivotalSocket::New();
  int failed = 0;
  {
    const QuietCerr quiet;
    failed = impl_->socket->ConnectToServer(host.c_str(), port);
  }
  if (failed != 0) {
    impl_->socket = nullptr;
    return false;
  }
  impl_->socket->SetSendTimeout(kMessageDeadlineMs);
  return true;
}

void IgtlLink::close() {
  if (impl_->socket.IsNotNull()) impl_->socket->CloseSocket();
  impl_->socket = nullptr;
}

bool IgtlLink::connected() const { return impl_->socket.IsNotNull() && impl_->socket->GetConnected() != 0; }

void IgtlLink::requestTrackingData() {
  if (!connected()) return;
  // Resolution 0: as fast as the server tracks.
  igtl::StartTrackingDataMessage::Pointer stt = igtl::StartTrackingDataMessage::New();
  stt->SetDeviceName("pivotal");
  stt->SetResolution(0);
  stt->Pack();
  impl_->socket->Send(stt->GetPackPointer(), stt->GetPackSize());
  igtl::StartQuaternionTrackingDataMessage::Pointer sttq = igtl::StartQuaternionTrackingDataMessage::New();
  sttq->SetDeviceName("pivotal");
  sttq->SetResolution(0);
  sttq->Pack();
  impl_->socket->Send(sttq->GetPackPointer(), sttq->GetPackSize());
}

std::uint64_t IgtlLink::pendingBytes() const {
  int n = 0;
  if (!connected() || ::ioctl(impl_->socket->descriptor(), FIONREAD, &n) != 0 || n < 0) return 0;
  return static_cast<std::uint64_t>(n);
}

std::uint64_t IgtlLink::bytesRead() const { return impl_->bytes_read; }

ReadResult IgtlLink::read(IgtlMessage& message, int wait_ms, IgtlCounts& counts, std::string& why,
                          const std::atomic<bool>* stop) {
  if (!connected()) {
    why = "not connected";
    return ReadResult::kLost;
  }
  Impl& d = *impl_;
  if (!d.readable(std::max(0, wait_ms))) return ReadResult::kTimeout;
  const ssize_t got = ::recv(d.socket->descriptor(), d.header, IGTL_HEADER_SIZE, MSG_DONTWAIT);
  if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return ReadResult::kTimeout;
  if (got < 0) {
    why = std::string("receive failed: ") + std::strerror(errno);
    return ReadResult::kLost;
  }
  if (got == 0) {
    why = "server closed the connection";
    return ReadResult::kLost;
  }
  // The message is timed from its first byte: a server that trickles bytes
  // never completes one in time, however often a byte comes.
  const Clock::time_point first_byte = Clock::now();
  Clock::time_point deadline = first_byte + std::chrono::milliseconds(kMessageDeadlineMs);
  std::uint64_t received = static_cast<std::uint64_t>(got);
  d.bytes_read += received;
  const auto failed = [&](Impl::Got g, std::uint64_t expected, const std::string& what) {
    if (g == Impl::Got::kStopped) return ReadResult::kInterrupted;
    if (g == Impl::Got::kStalled) {
      why = stallText(deadline - first_byte, received, expected, what);
      return ReadResult::kStalled;
    }
    why = "connection lost in the middle of " + what;
    return ReadResult::kLost;
  };
  if (const Impl::Got g =
          d.receive(d.header + got, static_cast<std::uint64_t>(IGTL_HEADER_SIZE - got), deadline, stop, received);
      g != Impl::Got::kDone)
    return failed(g, IGTL_HEADER_SIZE, "a message header");
  const HeaderCheck check = checkHeader(d.header, counts);
  why = check.why;
  if (check.action == HeaderCheck::kResync) return ReadResult::kLost;                       // reconnect
  deadline += std::chrono::milliseconds(static_cast<std::int64_t>(check.body_size >> 10));  // 1 s per MiB
  const std::uint64_t total = IGTL_HEADER_SIZE + check.body_size;
  const std::string what = "a message (header and " + std::to_string(check.body_size) + "-byte body)";
  if (check.action == HeaderCheck::kSkip) {
    const Impl::Got g = d.skip(check.body_size, deadline, stop, received);
    return g == Impl::Got::kDone ? ReadResult::kSkipped : failed(g, total, what);
  }
  d.body.resize(static_cast<std::size_t>(check.body_size));
  if (const Impl::Got g = d.receive(d.body.data(), check.body_size, deadline, stop, received); g != Impl::Got::kDone)
    return failed(g, total, what);
  return d.decoder.decode(d.header, d.body.data(), check.body_size, message, counts, why);
}

}  // namespace pivotal::io::detail
