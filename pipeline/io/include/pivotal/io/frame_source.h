#pragma once
// The one interface every input implements: pull-based and streaming.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/pose.h"

namespace pivotal::io {

/// One tool's pose in one frame. `tracker_from_tool` follows the convention of
/// pivotal::Pose; it is only meaningful when status == PoseStatus::kOk.
struct ToolSample {
  Pose tracker_from_tool = Pose::Identity();
  PoseStatus status = PoseStatus::kMissing;
};

/// One frame: a timestamp and one sample per tool of the source, in the order
/// of FrameSource::tools().
struct Frame {
  std::int64_t index = 0;    ///< 0-based position in the source
  double timestamp_s = 0.0;  ///< the source's own time [s] (double: epoch times)
  std::int64_t line = 0;     ///< first line of this frame in the file (0: not a text file)
  std::vector<ToolSample> tools;
  /// A switch or foot-pedal value recorded with the frame (≠ 0: pressed);
  /// empty when the source records none.
  std::optional<double> trigger;
};

/// A source yields frames in time order, one at a time; it never loads a whole
/// recording. Offline readers and live clients are interchangeable behind it.
class FrameSource {
 public:
  FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;
  virtual ~FrameSource() = default;

  /// Pose names the source carries, e.g. "StylusToTracker", fixed once open.
  [[nodiscard]] virtual const std::vector<std::string>& tools() const = 0;

  /// Fills `frame` with the next frame; returns false at the end of the data.
  /// Throws InputError (naming file and line) on input it cannot read.
  virtual bool next(Frame& frame) = 0;

  /// What the source noticed so far that the user should hear about
  /// (e.g. "file ends after 812 of 1000 declared frames: recovered").
  [[nodiscard]] virtual std::vector<std::string> warnings() const { return {}; }

  /// Other names the user may give for tool `index` (e.g. an NDI port:
  /// `Port01`, `0x01`), tried only when no pose name matches.
  [[nodiscard]] virtual std::vector<std::string> toolAliases(std::size_t /*index*/) const { return {}; }

  /// Human-readable description: format and path.
  [[nodiscard]] virtual std::string describe() const = 0;

  /// The number of frames the header declares, if any. Advisory only: never
  /// used to size memory.
  [[nodiscard]] virtual std::optional<std::int64_t> declaredFrames() const { return std::nullopt; }
};

/// Test hook: with `chunk_bytes` > 0, the text readers that parse large files
/// on two worker threads (PLUS .mha and .seq.nrrd, NDI Track CSV, 4x4 matrix
/// text, pose tables) do so for every file, in pieces of about that many bytes, so that
/// tests reach the parallel path with small files; with kReadOnOneThread
/// they never do (benchmarks compare the two); 0 restores the defaults
/// (files of 8 MiB and more, pieces of 1 MiB). The pivotal program sets it
/// from PIVOTAL_TEST_READ_CHUNK (apps/main.cpp); results and errors are the
/// same either way.
inline constexpr std::size_t kReadOnOneThread = static_cast<std::size_t>(-1);
void setParallelReadForTesting(std::size_t chunk_bytes);

}  // namespace pivotal::io
