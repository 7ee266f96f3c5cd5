#pragma once
// The live source: an OpenIGTLink client (FORMATS.md, "OpenIGTLink (live)")
// reading TRANSFORM, TDATA and QTDATA messages from PlusServer or 3D Slicer.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// Settings of a live OpenIGTLink source; `SourceSpec` carries them from the
/// command line or a config.
struct IgtlOptions {
  std::string host = "127.0.0.1";
  int port = 18944;  ///< OpenIGTLink's default port
  /// Tools to carry, primary first (a frame is emitted per primary message).
  /// A bare name `Stylus` is the pose `StylusToTracker` and matches devices
  /// (or TDATA elements) named `Stylus` or `StylusToTracker`; a name with
  /// `To` (`StylusToReference`) matches that device exactly. A bare primary
  /// name also matches `StylusToReference`: the constructor then waits for
  /// the primary's first message and names the pose after the device that
  /// sent it.
  std::vector<std::string> tools;
  double max_skew_ms = 50.0;    ///< [ms] older partner poses are kStale; 0: no limit (Slicer sends only on change)
  std::int64_t max_frames = 0;  ///< stop after this many frames; 0: no limit
  double duration_s = 0.0;      ///< [s] stop after this long; 0: no limit
  /// [s] stop after this long without a complete message for a carried tool
  /// (bytes that trickle in, or messages of other devices or types, are not
  /// activity); declared only once nothing is pending in the socket. 0: wait forever.
  double idle_timeout_s = 0.0;
  double connect_timeout_s = 10.0;          ///< [s] retry a server that is not up for this long
  double reconnect_timeout_s = 30.0;        ///< [s] after losing the server, give up after this long
  bool request_tdata = true;                ///< send STT_TDATA and STT_QTDATA after connecting
  const std::atomic<bool>* stop = nullptr;  ///< set by a signal handler: end cleanly
  /// Called on the reading thread whenever a wait for a message timed out
  /// (about every 50 ms of silence), so that a caller can flush what it has.
  std::function<void()> on_wait;
};

/// Messages the source could not use, by reason; each is counted and skipped.
struct IgtlCounts {
  std::int64_t messages = 0;      ///< headers received
  std::int64_t used = 0;          ///< messages that updated a carried tool
  std::int64_t bad_crc = 0;       ///< body CRC did not match the header's
  std::int64_t bad_size = 0;      ///< body size impossible for its type, or above the cap
  std::int64_t bad_header = 0;    ///< header version other than 1
  std::int64_t unknown_type = 0;  ///< a type pivotal does not read (body skipped)
  std::int64_t bad_pose = 0;      ///< rotation not orthonormal or NaN (kept as invalid)
  std::int64_t reconnects = 0;    ///< connections re-established after a loss
};

/// Parses `igtl://HOST[:PORT]` into `options` (host and port only). Throws
/// InputError naming the address when it is malformed.
void parseIgtlAddress(const std::string& address, IgtlOptions& options);

/// True for a source path of the form igtl://...
bool isIgtlAddress(const std::string& path);

class IgtlSource : public FrameSource {
 public:
  /// Connects (retrying until connect_timeout_s). Throws InputError naming
  /// the igtl:// address when no tool is named or no server answers.
  explicit IgtlSource(IgtlOptions options);
  ~IgtlSource() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override { return names_; }
  /// Blocks until the next primary-tool message, or returns false once a
  /// stopping condition holds (max frames, duration, idle timeout, stop flag,
  /// server lost beyond reconnect_timeout_s, a server fault: failure()).
  bool next(Frame& frame) override;
  [[nodiscard]] std::vector<std::string> warnings() const override;
  [[nodiscard]] std::string describe() const override { return address_; }

  [[nodiscard]] const IgtlCounts& counts() const;
  /// Why the stream ended ("", "max frames", "duration", "idle timeout",
  /// "stopped", "server lost", "server too slow", "corrupt stream").
  [[nodiscard]] const std::string& endReason() const;
  /// Non-empty when the stream ended through a fault of the server after
  /// frames were delivered: a message not complete within its deadline (timed
  /// from its first byte), or a run of messages that all failed their CRC.
  /// Names the address and what was received. The frames before it stand;
  /// the commands keep them and exit 1. The same fault before the first frame
  /// (or a stream that ends having sent only messages with a bad CRC) throws
  /// InputError from next() or the constructor instead.
  [[nodiscard]] const std::string& failure() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<std::string> names_;
  std::string address_;
};

}  // namespace pivotal::io
