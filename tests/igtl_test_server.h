#pragma once
// A small OpenIGTLink server for the tests and the benchmark, built on
// libopenigtlink: it listens on 127.0.0.1 (an ephemeral port), runs a script
// of messages in its own thread and stops by itself (every wait is bounded).

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pivotal/cal/pose.h"

namespace pivotal::test {

struct IgtlStep {
  enum Kind {
    kTransform,    ///< TRANSFORM of `device`
    kTdata,        ///< TDATA with one element per entry of `elements`
    kQtdata,       ///< QTDATA likewise
    kBadCrc,       ///< a TRANSFORM whose body was changed after packing
    kBadSize,      ///< a TRANSFORM header claiming 40 bytes, with 40 bytes
    kHugeBody,     ///< a TRANSFORM header claiming a body near 2^63 bytes
    kUnknownType,  ///< a STATUS message
    kReaccept,     ///< close the connection and wait for the client again
    kPause,        ///< send nothing for `pause_ms`
    kTrickle,      ///< a TRANSFORM sent one byte at a time, `pause_ms` between bytes
  };
  Kind kind = kTransform;
  std::string device = "StylusToTracker";
  Pose pose = Pose::Identity();
  double timestamp_s = 1000.0;
  std::vector<std::pair<std::string, Pose>> elements;  ///< TDATA/QTDATA
  int pause_ms = 0;                                    ///< kPause: how long; kTrickle: between bytes
  std::int64_t at_us = 0;                              ///< > 0: sent at this time after the script started (pacing)
};

class IgtlTestServer {
 public:
  /// Picks a free port now; the server starts listening after `start_delay_ms`.
  /// After the script it keeps the connection open up to `linger_ms` (less
  /// when the client closes first).
  explicit IgtlTestServer(std::vector<IgtlStep> script, int start_delay_ms = 0, int linger_ms = 3000);
  ~IgtlTestServer();  ///< joins the thread (bounded by the script and the linger time)
  IgtlTestServer(const IgtlTestServer&) = delete;
  IgtlTestServer& operator=(const IgtlTestServer&) = delete;

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] std::string address() const { return "igtl://127.0.0.1:" + std::to_string(port_); }
  /// Types of the messages the client sent (e.g. STT_TDATA), in order.
  [[nodiscard]] std::vector<std::string> received() const;
  /// Connections accepted so far.
  [[nodiscard]] int connections() const { return state_->connections.load(); }
  /// Steady-clock time [ns] at which each pose message was handed to the socket.
  [[nodiscard]] std::vector<std::int64_t> sentTimes() const;
  /// Messages handed to the socket so far (whole ones; a trickled one counts
  /// once it is all sent).
  [[nodiscard]] std::size_t sent() const;
  /// Steady-clock time [ns] at which the server found the client gone while
  /// sending (0: not yet).
  [[nodiscard]] std::int64_t clientGoneAt() const { return state_->client_gone_ns.load(); }
  /// Waits for the script to end (bounded).
  void join();

  /// What the server thread shares with the test.
  struct State {
    std::atomic<int> connections{0};
    mutable std::mutex mutex;
    std::vector<std::string> received;
    std::vector<std::int64_t> sent_ns;
    std::atomic<std::int64_t> client_gone_ns{0};
  };

 private:
  int port_ = 0;
  std::shared_ptr<State> state_ = std::make_shared<State>();
  std::thread thread_;
};

/// A port on 127.0.0.1 that nothing listens on (just released by the system).
int unusedPort();

/// Pose with a rotation about a non-trivial axis, for sequences.
Pose testPose(int i);

}  // namespace pivotal::test
