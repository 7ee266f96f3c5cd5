#pragma once
// One OpenIGTLink connection: reads one message at a time through
// libopenigtlink, checks what the library trusts blindly (body sizes,
// versions), and decodes TRANSFORM, TDATA and QTDATA into poses.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/cal/pose.h"
#include "pivotal/io/igtl_source.h"

namespace pivotal::io::detail {

struct IgtlPose {
  std::string name;  ///< device name (TRANSFORM) or element name (TDATA/QTDATA)
  Pose tracker_from_tool = Pose::Identity();
  PoseStatus status = PoseStatus::kOk;
};

struct IgtlMessage {
  std::string type;  ///< "TRANSFORM", "TDATA", "QTDATA"
  std::string device;
  double timestamp_s = 0.0;  ///< header timestamp (0: the sender set none)
  bool is_list = false;      ///< TDATA/QTDATA: a snapshot of every visible tool
  std::vector<IgtlPose> poses;
};

enum class ReadResult {
  kMessage,      ///< `message` holds poses
  kTimeout,      ///< no byte of a message is pending: nothing arrived within the wait
  kSkipped,      ///< a message was read and counted as unusable
  kLost,         ///< the connection closed or lost sync
  kStalled,      ///< a message was not complete within its deadline, timed from its first byte
  kInterrupted,  ///< the stop flag was set while a message was coming in
};

/// How long a message may take from its first byte to its last: a fixed
/// allowance plus one second per MiB of body. A server that trickles bytes
/// (one every 150 ms) never completes a message in time and is dropped.
inline constexpr int kMessageDeadlineMs = 2000;

/// A body larger than this is refused: no tracking message comes near it,
/// and the header's BODY_SIZE must never size an allocation by itself.
inline constexpr std::uint64_t kMaxBodyBytes = std::uint64_t{16} << 20;

/// Size of an OpenIGTLink version-1 header.
inline constexpr std::size_t kIgtlHeaderBytes = 58;

/// What a header says about the body that follows it.
struct HeaderCheck {
  enum Action {
    kDecode,  ///< a TRANSFORM/TDATA/QTDATA body of a possible size: read and decode it
    kSkip,    ///< a body to read past (counted: other type, header version, impossible size for the type)
    kResync,  ///< BODY_SIZE above the cap: the stream position is unknowable
  };
  Action action = kResync;
  std::uint64_t body_size = 0;
  std::string why;
};

/// Checks a raw header (kIgtlHeaderBytes bytes, network byte order) before a
/// byte of its body is read; counts what it refuses. The socket path and the
/// fuzz target share it.
HeaderCheck checkHeader(const unsigned char* header, IgtlCounts& counts);

/// Decodes messages through libopenigtlink from raw bytes: a header that
/// checkHeader accepted (kDecode) and its whole body.
class IgtlDecoder {
 public:
  IgtlDecoder();
  ~IgtlDecoder();
  IgtlDecoder(const IgtlDecoder&) = delete;
  IgtlDecoder& operator=(const IgtlDecoder&) = delete;

  /// kMessage with the poses, or kSkipped (bad CRC, counted) with `why`.
  ReadResult decode(const unsigned char* header, const unsigned char* body, std::uint64_t body_size,
                    IgtlMessage& message, IgtlCounts& counts, std::string& why);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class IgtlLink {
 public:
  IgtlLink();
  ~IgtlLink();
  IgtlLink(const IgtlLink&) = delete;
  IgtlLink& operator=(const IgtlLink&) = delete;

  /// One connection attempt; true when connected.
  bool connect(const std::string& host, int port);
  void close();
  [[nodiscard]] bool connected() const;

  /// Asks for TDATA and QTDATA streams (STT_TDATA, STT_QTDATA).
  void requestTrackingData();

  /// Waits up to `wait_ms` for a message to start, then reads it whole
  /// within kMessageDeadlineMs of its first byte. Bytes already in the socket
  /// are always read before a wait or a deadline is declared over (a process
  /// stopped with SIGSTOP and continued reads what arrived meanwhile).
  /// `why` receives the reason on kSkipped, kLost and kStalled; `stop`, when
  /// set while a message is coming in, gives kInterrupted.
  ReadResult read(IgtlMessage& message, int wait_ms, IgtlCounts& counts, std::string& why,
                  const std::atomic<bool>* stop = nullptr);

  /// Bytes waiting in the socket now (0 when not connected).
  [[nodiscard]] std::uint64_t pendingBytes() const;
  /// Bytes read over every connection so far.
  [[nodiscard]] std::uint64_t bytesRead() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io::detail
