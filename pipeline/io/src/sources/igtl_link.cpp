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

#include <algorithm>
#include <cstring>
#include <iostream>
#include <sstream>
#include <vector>

namespace pivotal::io::detail {

namespace {

// Once a message has started, the rest of it must follow within this time;
// a server that stalls mid-message has lost sync and is reconnected.
constexpr int kMessageTimeoutMs = 2000;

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
  igtl::ClientSocket::Pointer socket;
  IgtlDecoder decoder;
  unsigned char header[IGTL_HEADER_SIZE] = {};
  std::vector<unsigned char> body;  // reused; at most kMaxBodyBytes (checked before it grows)
  int timeout_ms = -1;              // the socket's receive timeout now (setsockopt only on change)

  void setTimeout(int ms) {
    if (ms == timeout_ms) return;
    socket->SetReceiveTimeout(ms);
    timeout_ms = ms;
  }

  // Reads exactly `size` bytes; false on close, timeout or error.
  bool receive(void* data, std::uint64_t size) {
    if (size == 0) return true;
    return socket->Receive(data, static_cast<int>(size), 1) == static_cast<int>(size);
  }

  // Discards a body. Not the library's Skip(): it loops forever on a closed
  // connection (its Receive returns 0 and the remaining count never shrinks).
  bool skip(std::uint64_t size) {
    char buffer[4096];
    while (size > 0) {
      const std::uint64_t chunk = std::min<std::uint64_t>(size, sizeof buffer);
      if (!receive(buffer, chunk)) return false;
      size -= chunk;
    }
    return true;
  }
};

IgtlLink::IgtlLink() : impl_(std::make_unique<Impl>()) {}
IgtlLink::~IgtlLink() { close(); }

bool IgtlLink::connect(const std::string& host, int port) {
  close();
  impl_->socket = igtl::ClientSocket::New();
  impl_->timeout_ms = -1;
  int failed = 0;
  {
    const QuietCerr quiet;
    failed = impl_->socket->ConnectToServer(host.c_str(), port);
  }
  if (failed != 0) {
    impl_->socket = nullptr;
    return false;
  }
  impl_->socket->SetSendTimeout(kMessageTimeoutMs);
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

ReadResult IgtlLink::read(IgtlMessage& message, int wait_ms, IgtlCounts& counts, std::string& why) {
  if (!connected()) {
    why = "not connected";
    return ReadResult::kLost;
  }
  Impl& d = *impl_;
  // Wait for the first bytes with a short timeout (readFully = 0 returns
  // what one recv gives), so that a timeout never discards part of a header.
  d.setTimeout(std::max(1, wait_ms));
  const int got = d.socket->Receive(d.header, IGTL_HEADER_SIZE, 0);
  if (got < 0) return ReadResult::kTimeout;
  if (got == 0) {
    why = "server closed the connection";
    return ReadResult::kLost;
  }
  d.setTimeout(kMessageTimeoutMs);
  if (got < IGTL_HEADER_SIZE && !d.receive(d.header + got, static_cast<std::uint64_t>(IGTL_HEADER_SIZE - got))) {
    why = "connection lost in the middle of a header";
    return ReadResult::kLost;
  }
  const HeaderCheck check = checkHeader(d.header, counts);
  why = check.why;
  if (check.action == HeaderCheck::kResync) return ReadResult::kLost;  // reconnect
  if (check.action == HeaderCheck::kSkip) return d.skip(check.body_size) ? ReadResult::kSkipped : ReadResult::kLost;
  d.body.resize(static_cast<std::size_t>(check.body_size));
  if (!d.receive(d.body.data(), check.body_size)) {
    why = "connection lost in the middle of a message";
    return ReadResult::kLost;
  }
  return d.decoder.decode(d.header, d.body.data(), check.body_size, message, counts, why);
}

}  // namespace pivotal::io::detail
