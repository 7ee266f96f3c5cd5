#pragma once
// An OpenIGTLink client for the tests, playing 3D Slicer's OpenIGTLinkIF
// against `--publish`: it connects to 127.0.0.1 (retrying), reads in its own
// thread and decodes TRANSFORM, POINT and POLYDATA through libopenigtlink
// (CRC checked). A "stuck" client connects with a small receive buffer and
// never reads, as a client whose process hangs.

#include <Eigen/Core>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pivotal::test {

struct ReceivedPoint {
  std::string name, group;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  unsigned char rgba[4] = {0, 0, 0, 0};
  double radius = 0.0;
};

struct ReceivedPolyData {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<unsigned>> lines;
  int vertices = 0;  ///< vertex cells
};

struct Received {
  std::vector<std::pair<std::string, std::string>> order;  ///< (type, device) of every message, in order
  std::map<std::string, Eigen::Matrix4d> transforms;       ///< newest TRANSFORM by device
  std::map<std::string, double> transform_times;           ///< its header timestamp [s]
  std::map<std::string, int> transform_counts;
  std::map<std::string, std::vector<ReceivedPoint>> points;  ///< newest POINT by device
  std::map<std::string, ReceivedPolyData> polydata;          ///< newest POLYDATA by device
  int bad_crc = 0;
};

class IgtlTestClient {
 public:
  /// Connects (retrying up to `connect_timeout_ms`) and starts reading, or,
  /// with `stuck`, connects and never reads.
  explicit IgtlTestClient(int port, bool stuck = false, int connect_timeout_ms = 5000);
  ~IgtlTestClient();
  IgtlTestClient(const IgtlTestClient&) = delete;
  IgtlTestClient& operator=(const IgtlTestClient&) = delete;

  [[nodiscard]] bool connected() const { return fd_ >= 0; }
  /// True once the server closed the connection.
  [[nodiscard]] bool closedByServer() const { return closed_; }
  [[nodiscard]] Received received() const;
  /// Waits up to `ms` for the server to close the connection.
  bool waitClosed(int ms) const;

 private:
  void run();
  int fd_ = -1;
  std::atomic<bool> stop_{false}, closed_{false};
  mutable std::mutex mutex_;
  Received got_;
  std::thread thread_;
};

}  // namespace pivotal::test
