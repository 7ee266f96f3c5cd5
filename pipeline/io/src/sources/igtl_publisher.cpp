// pivotal as an OpenIGTLink server. libopenigtlink packs every message (header,
// body, CRC); the sockets are plain POSIX ones, because the library's server
// socket binds every interface and blocks on send, and pivotal must listen on
// loopback by default and never wait for a client (policy: igtl_publisher.h).
#include "pivotal/io/igtl_publisher.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <igtlPointMessage.h>
#include <igtlPolyDataMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTransformMessage.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

namespace pivotal::io {
namespace {

using Clock = std::chrono::steady_clock;
using Bytes = std::shared_ptr<const std::string>;
constexpr int kPollMs = 50;  // how often idle threads look at their flags

// The name of a point, cut to what a POINT element holds (64 bytes with the
// terminator) without splitting a UTF-8 sequence.
std::string pointName(const std::string& label) {
  constexpr std::size_t kMax = 63;
  if (label.size() <= kMax) return label;
  std::size_t n = kMax;
  while (n > 0 && (static_cast<unsigned char>(label[n]) & 0xC0u) == 0x80u) --n;
  return label.substr(0, n);
}

template <class Message>
Bytes packed(Message& msg, const std::string& name, double timestamp_s) {
  msg->SetDeviceName(name.c_str());
  igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
  ts->SetTime(timestamp_s);
  msg->SetTimeStamp(ts);
  msg->Pack();
  return std::make_shared<const std::string>(static_cast<const char*>(msg->GetPackPointer()),
                                             static_cast<std::size_t>(msg->GetPackSize()));
}

std::string peerName(const sockaddr_in& a) {
  char text[INET_ADDRSTRLEN] = {0};
  ::inet_ntop(AF_INET, &a.sin_addr, text, sizeof text);
  return std::string(text) + ":" + std::to_string(ntohs(a.sin_port));
}

}  // namespace

PublishAddress parsePublishAddress(const std::string& text) {
  PublishAddress out;
  const std::size_t colon = text.rfind(':');
  const std::string digits = colon == std::string::npos ? text : text.substr(colon + 1);
  if (colon != std::string::npos) out.address = text.substr(0, colon);
  if (out.address == "localhost") out.address = "127.0.0.1";
  in_addr probe{};
  if (out.address.empty() || ::inet_pton(AF_INET, out.address.c_str(), &probe) != 1)
    throw std::invalid_argument("'" + text + "': expected [ADDR:]PORT with an IPv4 address (e.g. 18945 or " +
                                "127.0.0.1:18945)");
  if (digits.empty() || digits.size() > 5 || digits.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(digits) > 65535)
    throw std::invalid_argument("'" + text + "': port '" + digits + "' is not a number from 0 to 65535");
  out.port = std::stoi(digits);
  return out;
}

void checkIgtlDeviceName(const std::string& name) {
  if (name.empty() || name.size() > kIgtlDeviceNameBytes)
    throw std::invalid_argument("OpenIGTLink device name '" + name + "' must have 1 to " +
                                std::to_string(kIgtlDeviceNameBytes) + " bytes");
}

namespace {

struct Counters {
  std::atomic<std::int64_t> published{0}, sent{0}, replaced{0}, accepted{0}, dropped{0}, closed{0};
};

// One connected client: its socket, its pending messages (at most one per
// device name) and the thread that writes them.
struct Client {
  int fd = -1;
  std::string peer;
  std::mutex mutex;
  std::condition_variable wake;
  std::vector<std::pair<std::string, Bytes>> pending;  // oldest first
  bool closing = false;
  Clock::time_point flush_deadline{};
  std::atomic<bool> done{false};
  std::thread thread;

  // A newer message of a device replaces the one still waiting; returns
  // true when it did.
  bool enqueue(const std::string& name, const Bytes& bytes) {
    std::lock_guard<std::mutex> lock(mutex);
    bool replaced = false;
    const auto it = std::find_if(pending.begin(), pending.end(), [&](const auto& p) { return p.first == name; });
    if (it != pending.end()) {
      it->second = bytes;
      replaced = true;
    } else {
      pending.emplace_back(name, bytes);
    }
    wake.notify_one();
    return replaced;
  }
};

// Reads and discards what the client sent (3D Slicer may send its own
// messages); false when it closed the connection.
bool drain(int fd) {
  char sink[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
    if (n > 0) continue;
    if (n == 0) return false;
    return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
  }
}

}  // namespace

struct IgtlPublisher::Impl {
  PublisherOptions options;
  int listen_fd = -1;
  int port = 0;
  std::atomic<bool> stop_accepting{false};
  std::thread acceptor;
  mutable std::mutex mutex;  // latest, clients; taken before any Client::mutex
  std::map<std::string, Bytes> latest;
  std::vector<std::shared_ptr<Client>> clients;
  Counters counts;
  bool closed = false;
  // Large messages (points, the sweep) are packed on their own thread, so
  // that a sweep of 10^5 points costs the capture a copy, not the packing:
  // one job per device waits, a newer one replaces it.
  std::mutex pack_mutex;
  std::condition_variable pack_wake;
  std::vector<std::pair<std::string, std::function<Bytes()>>> pack_jobs;
  bool pack_stop = false;
  std::thread packer;

  void defer(const std::string& name, std::function<Bytes()> job) {
    std::lock_guard<std::mutex> lock(pack_mutex);
    const auto it = std::find_if(pack_jobs.begin(), pack_jobs.end(), [&](const auto& j) { return j.first == name; });
    if (it != pack_jobs.end())
      it->second = std::move(job);
    else
      pack_jobs.emplace_back(name, std::move(job));
    pack_wake.notify_one();
  }

  // Packs what waits until stopped; the jobs left at the stop are packed too.
  void pack_loop() {
    for (;;) {
      std::pair<std::string, std::function<Bytes()>> job;
      {
        std::unique_lock<std::mutex> lock(pack_mutex);
        pack_wake.wait(lock, [&] { return !pack_jobs.empty() || pack_stop; });
        if (pack_jobs.empty()) return;
        job = std::move(pack_jobs.front());
        pack_jobs.erase(pack_jobs.begin());
      }
      publish(job.first, job.second());
    }
  }

  void log(const std::string& line) const {
    if (options.log) options.log(line);
  }

  void publish(const std::string& name, const Bytes& bytes) {
    std::lock_guard<std::mutex> lock(mutex);
    latest[name] = bytes;
    for (const auto& c : clients)
      if (!c->done && c->enqueue(name, bytes)) ++counts.replaced;
  }

  // The client's thread: writes each pending message whole, non-blocking.
  void serve(Client& c) {
    const auto stall = std::chrono::milliseconds(options.stall_timeout_ms);
    std::string why;
    for (;;) {
      Bytes msg;
      {
        std::unique_lock<std::mutex> lock(c.mutex);
        c.wake.wait_for(lock, std::chrono::milliseconds(kPollMs), [&] { return !c.pending.empty() || c.closing; });
        if (c.closing && (c.pending.empty() || Clock::now() > c.flush_deadline)) break;
        if (!c.pending.empty()) {
          msg = c.pending.front().second;
          c.pending.erase(c.pending.begin());
        }
      }
      if (!msg) {
        if (!drain(c.fd)) {
          why = "closed the connection";
          break;
        }
        continue;
      }
      std::size_t off = 0;
      Clock::time_point progress = Clock::now();
      while (off < msg->size() && why.empty()) {
        pollfd p{c.fd, POLLOUT | POLLIN, 0};
        if (::poll(&p, 1, kPollMs) < 0 && errno != EINTR) why = "socket error";
        if ((p.revents & POLLIN) != 0 && !drain(c.fd)) why = "closed the connection";
        if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) why = "closed the connection";
        if (why.empty() && (p.revents & POLLOUT) != 0) {
          const ssize_t n = ::send(c.fd, msg->data() + off, msg->size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
          if (n > 0) {
            off += static_cast<std::size_t>(n);
            progress = Clock::now();
          } else if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            why = "closed the connection";
          }
        }
        if (why.empty() && Clock::now() - progress > stall) {
          why = "dropped: it took no data for " + std::to_string(options.stall_timeout_ms) + " ms";
          ++counts.dropped;
        }
        if (why.empty() && off < msg->size()) {
          std::lock_guard<std::mutex> lock(c.mutex);
          if (c.closing && Clock::now() > c.flush_deadline) why = "closed at the end (flush time over)";
        }
      }
      if (!why.empty()) break;
      ++counts.sent;
    }
    if (why.rfind("closed the connection", 0) == 0) ++counts.closed;
    if (!why.empty()) log("client " + c.peer + " " + why);
    ::close(c.fd);
    c.done = true;
  }

  void accept_loop() {
    while (!stop_accepting) {
      pollfd p{listen_fd, POLLIN, 0};
      if (::poll(&p, 1, kPollMs) <= 0 || (p.revents & POLLIN) == 0) {
        reap();
        continue;
      }
      sockaddr_in peer{};
      socklen_t len = sizeof peer;
      const int fd = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) continue;
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      reap();
      std::lock_guard<std::mutex> lock(mutex);
      if (static_cast<int>(clients.size()) >= options.max_clients) {
        ::close(fd);
        ++counts.closed;
        log("client " + peerName(peer) + " refused: " + std::to_string(options.max_clients) + " clients already");
        continue;
      }
      auto c = std::make_shared<Client>();
      c->fd = fd;
      c->peer = peerName(peer);
      // A client that connects late gets the newest message of every device
      // (the tip calibration is sent once, at the start).
      for (const auto& [name, bytes] : latest) c->pending.emplace_back(name, bytes);
      ++counts.accepted;
      log("client " + c->peer + " connected");
      Client* raw = c.get();
      c->thread = std::thread([this, raw] { serve(*raw); });
      clients.push_back(std::move(c));
    }
  }

  // Joins the threads of clients that are gone.
  void reap() {
    std::vector<std::shared_ptr<Client>> gone;
    {
      std::lock_guard<std::mutex> lock(mutex);
      const auto mid = std::stable_partition(clients.begin(), clients.end(), [](const auto& c) { return !c->done; });
      gone.assign(mid, clients.end());
      clients.erase(mid, clients.end());
    }
    for (const auto& c : gone) c->thread.join();
  }
};

IgtlPublisher::IgtlPublisher(const PublisherOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  const PublishAddress& at = options.listen;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(at.port));
  if (::inet_pton(AF_INET, at.address.c_str(), &addr.sin_addr) != 1)
    throw std::runtime_error("cannot publish on '" + at.address + "': not an IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(std::string("cannot open a socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 8) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("cannot publish on " + at.address + ":" + std::to_string(at.port) + ": " + why);
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  impl_->listen_fd = fd;
  impl_->port = ntohs(addr.sin_port);
  impl_->acceptor = std::thread([this] { impl_->accept_loop(); });
  impl_->packer = std::thread([this] { impl_->pack_loop(); });
}

IgtlPublisher::~IgtlPublisher() { close(); }

int IgtlPublisher::port() const { return impl_->port; }

std::string IgtlPublisher::address() const { return impl_->options.listen.address; }

void IgtlPublisher::publishTransform(const std::string& name, const Eigen::Isometry3d& parent_from_child,
                                     double timestamp_s) {
  igtl::TransformMessage::Pointer msg = igtl::TransformMessage::New();
  igtl::Matrix4x4 m;
  igtl::IdentityMatrix(m);
  const Eigen::Matrix4d& t = parent_from_child.matrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m[r][c] = static_cast<float>(t(r, c));
  msg->SetMatrix(m);
  ++impl_->counts.published;
  impl_->publish(name, packed(msg, name, timestamp_s));
}

void IgtlPublisher::publishPoints(const std::string& name, const std::vector<PublishedPoint>& points,
                                  double timestamp_s) {
  ++impl_->counts.published;
  impl_->defer(name, [name, points, timestamp_s] {
    igtl::PointMessage::Pointer msg = igtl::PointMessage::New();
    for (const PublishedPoint& p : points) {
      igtl::PointElement::Pointer e = igtl::PointElement::New();
      e->SetName(pointName(p.label).c_str());
      // 3D Slicer shows a point selected unless its group is "Unselected", and
      // hidden when its alpha is 0.
      e->SetGroupName("Landmark");
      e->SetRGBA(255, 160, 0, 255);
      e->SetPosition(static_cast<float>(p.position_mm.x()), static_cast<float>(p.position_mm.y()),
                     static_cast<float>(p.position_mm.z()));
      e->SetRadius(static_cast<float>(p.radius_mm));
      e->SetOwner("");
      msg->AddPointElement(e);
    }
    return packed(msg, name, timestamp_s);
  });
}

void IgtlPublisher::publishPolyData(const std::string& name, const std::vector<Eigen::Vector3f>& points_mm,
                                    double timestamp_s) {
  ++impl_->counts.published;
  impl_->defer(name, [name, points_mm, timestamp_s] {
    igtl::PolyDataMessage::Pointer msg = igtl::PolyDataMessage::New();
    igtl::PolyDataPointArray::Pointer array = igtl::PolyDataPointArray::New();
    for (const Eigen::Vector3f& p : points_mm) array->AddPoint(p.x(), p.y(), p.z());
    msg->SetPoints(array);
    // One polyline through the points in capture order. No vertex cells: 3D
    // Slicer's OpenIGTLinkIF reads only the first of several vertex cells right.
    if (points_mm.size() >= 2) {
      std::vector<igtlUint32> ids(points_mm.size());
      for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<igtlUint32>(i);
      igtl::PolyDataCellArray::Pointer lines = igtl::PolyDataCellArray::New();
      lines->AddCell(static_cast<int>(ids.size()), ids.data());
      msg->SetLines(lines);
    }
    return packed(msg, name, timestamp_s);
  });
}

int IgtlPublisher::clients() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return static_cast<int>(
      std::count_if(impl_->clients.begin(), impl_->clients.end(), [](const auto& c) { return !c->done; }));
}

PublisherStats IgtlPublisher::stats() const {
  const Counters& c = impl_->counts;
  return {c.published, c.sent, c.replaced, c.accepted, c.dropped, c.closed};
}

void IgtlPublisher::close(int flush_ms) {
  if (impl_->closed) return;
  impl_->closed = true;
  impl_->stop_accepting = true;
  if (impl_->acceptor.joinable()) impl_->acceptor.join();
  ::close(impl_->listen_fd);
  {
    std::lock_guard<std::mutex> lock(impl_->pack_mutex);
    impl_->pack_stop = true;
    impl_->pack_wake.notify_one();
  }
  if (impl_->packer.joinable()) impl_->packer.join();
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    all = impl_->clients;
    impl_->clients.clear();
  }
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(flush_ms);
  for (const auto& c : all) {
    std::lock_guard<std::mutex> lock(c->mutex);
    c->closing = true;
    c->flush_deadline = deadline;
    c->wake.notify_one();
  }
  for (const auto& c : all) c->thread.join();
}

}  // namespace pivotal::io
