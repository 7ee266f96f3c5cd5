#pragma once
// pivotal as an OpenIGTLink server (`--publish [ADDR:]PORT`): 3D Slicer's
// OpenIGTLinkIF connects as a client and receives TRANSFORM messages (the tip
// calibration, the live pointer, a registration), POINT messages (captured
// landmarks, shown as a markups point list) and POLYDATA (the sweep, shown as
// a model). docs/digitize.md, "Publishing to 3D Slicer", names the messages.
//
// Send policy: the capture never waits on a client. A publish call never
// touches a socket: a TRANSFORM is packed at once, points and poly data are
// copied and packed on the publisher's own thread (a newer message of a
// device replaces one not packed yet), and each packed message goes to every
// client's queue under a short lock. Each client has its own sending thread and at most
// one pending message per device name: a newer message of the same device
// replaces the one still waiting (a slow client skips intermediate updates,
// it never builds a backlog). A client that accepts no byte for
// `stall_timeout_ms` while it has data waiting, or that closes, is dropped.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace pivotal::io {

/// Where to listen: `PORT` (on 127.0.0.1) or `ADDR:PORT` (an IPv4 address,
/// or `localhost`). Port 0 picks a free port.
struct PublishAddress {
  std::string address = "127.0.0.1";
  int port = 18945;
};

/// Parses `[ADDR:]PORT`. Throws std::invalid_argument naming the text.
PublishAddress parsePublishAddress(const std::string& text);

/// OpenIGTLink device names are at most this many bytes.
inline constexpr std::size_t kIgtlDeviceNameBytes = 20;

/// Throws std::invalid_argument when `name` is empty or longer than an
/// OpenIGTLink device name may be.
void checkIgtlDeviceName(const std::string& name);

/// One point of a POINT message (a landmark).
struct PublishedPoint {
  std::string label;  ///< the markups control point's label (at most 63 bytes are sent)
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double radius_mm = 0.0;  ///< sent as the point's radius (3D Slicer does not show it)
};

struct PublisherOptions {
  PublishAddress listen;
  int stall_timeout_ms = 2000;  ///< a client that takes no byte for this long while data waits is dropped
  int max_clients = 8;          ///< further connections are closed at once
  /// Called from the publisher's threads with one line about a client
  /// (connected, dropped and why). Empty: silent.
  std::function<void(const std::string&)> log;
};

struct PublisherStats {
  std::int64_t published = 0;  ///< messages handed to publish*()
  std::int64_t sent = 0;       ///< messages written whole to a client (summed over clients)
  std::int64_t replaced = 0;   ///< messages a newer one of the same device replaced before sending
  std::int64_t clients_accepted = 0;
  std::int64_t clients_dropped = 0;  ///< stalled (took no byte for stall_timeout_ms)
  std::int64_t clients_closed = 0;   ///< closed by the client, or refused (max_clients)
};

class IgtlPublisher {
 public:
  /// Binds and starts listening now. Throws std::runtime_error when the
  /// address cannot be bound (in use, not a local address).
  explicit IgtlPublisher(const PublisherOptions& options);
  /// Gives every client up to `flush_ms` of close() to take what waits, then closes.
  ~IgtlPublisher();
  IgtlPublisher(const IgtlPublisher&) = delete;
  IgtlPublisher& operator=(const IgtlPublisher&) = delete;

  /// The port listened on (the one picked when asked for 0).
  [[nodiscard]] int port() const;
  [[nodiscard]] std::string address() const;

  /// TRANSFORM `name` with the matrix of `parent_from_child` (PLUS naming:
  /// `StylusToReference` carries reference_from_stylus), translation in mm.
  /// A client that connects later receives the newest message of every device.
  void publishTransform(const std::string& name, const Eigen::Isometry3d& parent_from_child, double timestamp_s);
  /// POINT `name` with every point (a client's list is replaced by each message).
  void publishPoints(const std::string& name, const std::vector<PublishedPoint>& points, double timestamp_s);
  /// POLYDATA `name`: the points, joined in order by one polyline (no vertex cells).
  void publishPolyData(const std::string& name, const std::vector<Eigen::Vector3f>& points_mm, double timestamp_s);

  /// Clients connected now.
  [[nodiscard]] int clients() const;
  [[nodiscard]] PublisherStats stats() const;

  /// Stops accepting, lets every client send what waits for at most
  /// `flush_ms`, then closes them all. Idempotent.
  void close(int flush_ms = 1000);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io
