#include "igtl_test_client.h"

#include <arpa/inet.h>
#include <igtlMessageHeader.h>
#include <igtlPointMessage.h>
#include <igtlPolyDataMessage.h>
#include <igtlTransformMessage.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <list>

namespace pivotal::test {
namespace {

using Clock = std::chrono::steady_clock;

int connectTo(int port, bool small_buffer, int timeout_ms) {
  const Clock::time_point end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  do {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (small_buffer) {
      const int size = 2048;
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) return fd;
    ::close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (Clock::now() < end);
  return -1;
}

}  // namespace

IgtlTestClient::IgtlTestClient(int port, bool stuck, int connect_timeout_ms) {
  fd_ = connectTo(port, stuck, connect_timeout_ms);
  if (fd_ >= 0 && !stuck) thread_ = std::thread([this] { run(); });
}

IgtlTestClient::~IgtlTestClient() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
}

Received IgtlTestClient::received() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return got_;
}

bool IgtlTestClient::waitClosed(int ms) const {
  const Clock::time_point end = Clock::now() + std::chrono::milliseconds(ms);
  while (!closed_ && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return closed_;
}

void IgtlTestClient::run() {
  // Reads exactly n bytes; false when the server closed or the test ends.
  const auto read_all = [this](void* data, std::size_t n) {
    std::size_t have = 0;
    while (have < n) {
      if (stop_) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t r = ::recv(fd_, static_cast<char*>(data) + have, n - have, 0);
      if (r <= 0) {
        closed_ = true;
        return false;
      }
      have += static_cast<std::size_t>(r);
    }
    return true;
  };
  for (;;) {
    igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
    header->InitPack();
    if (!read_all(header->GetPackPointer(), static_cast<std::size_t>(header->GetPackSize()))) return;
    header->Unpack();
    const std::string type = header->GetDeviceType(), device = header->GetDeviceName();
    igtl::MessageBase::Pointer body;
    if (type == "TRANSFORM") body = igtl::TransformMessage::New();
    if (type == "POINT") body = igtl::PointMessage::New();
    if (type == "POLYDATA") body = igtl::PolyDataMessage::New();
    std::vector<char> skip;
    if (body.IsNull()) {
      skip.resize(header->GetBodySizeToRead());
      if (!read_all(skip.data(), skip.size())) return;
      std::lock_guard<std::mutex> lock(mutex_);
      got_.order.emplace_back(type, device);
      continue;
    }
    body->SetMessageHeader(header);
    body->AllocatePack();
    if (!read_all(body->GetPackBodyPointer(), static_cast<std::size_t>(body->GetPackBodySize()))) return;
    const int unpacked = body->Unpack(1);
    std::lock_guard<std::mutex> lock(mutex_);
    got_.order.emplace_back(type, device);
    if ((unpacked & igtl::MessageHeader::UNPACK_BODY) == 0) {
      ++got_.bad_crc;
      continue;
    }
    if (type == "TRANSFORM") {
      auto* t = dynamic_cast<igtl::TransformMessage*>(body.GetPointer());
      igtl::Matrix4x4 m;
      t->GetMatrix(m);
      Eigen::Matrix4d out;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out(r, c) = static_cast<double>(m[r][c]);
      got_.transforms[device] = out;
      igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
      t->GetTimeStamp(ts);
      got_.transform_times[device] = ts->GetTimeStamp();
      ++got_.transform_counts[device];
    } else if (type == "POINT") {
      auto* pm = dynamic_cast<igtl::PointMessage*>(body.GetPointer());
      std::vector<ReceivedPoint> points;
      for (int i = 0; i < pm->GetNumberOfPointElement(); ++i) {
        igtl::PointElement::Pointer e;
        pm->GetPointElement(i, e);
        ReceivedPoint p;
        p.name = e->GetName();
        p.group = e->GetGroupName();
        float x[3];
        e->GetPosition(x);
        p.position_mm = Eigen::Vector3f(x[0], x[1], x[2]).cast<double>();
        e->GetRGBA(p.rgba);
        p.radius = static_cast<double>(e->GetRadius());
        points.push_back(p);
      }
      got_.points[device] = points;
    } else {
      auto* pd = dynamic_cast<igtl::PolyDataMessage*>(body.GetPointer());
      ReceivedPolyData out;
      igtl::PolyDataPointArray::Pointer points = pd->GetPoints();
      for (int i = 0; points.IsNotNull() && i < points->GetNumberOfPoints(); ++i) {
        igtlFloat32 x[3];
        points->GetPoint(static_cast<unsigned>(i), x);
        out.points.push_back(Eigen::Vector3f(x[0], x[1], x[2]).cast<double>());
      }
      igtl::PolyDataCellArray::Pointer lines = pd->GetLines();
      for (unsigned i = 0; lines.IsNotNull() && i < lines->GetNumberOfCells(); ++i) {
        std::list<igtlUint32> cell;
        lines->GetCell(i, cell);
        out.lines.emplace_back(cell.begin(), cell.end());
      }
      igtl::PolyDataCellArray::Pointer verts = pd->GetVertices();
      out.vertices = verts.IsNotNull() ? static_cast<int>(verts->GetNumberOfCells()) : 0;
      got_.polydata[device] = out;
    }
  }
}

}  // namespace pivotal::test
