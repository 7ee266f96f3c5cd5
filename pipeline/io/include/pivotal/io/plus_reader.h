#pragma once
// Reading PLUS sequence metafiles (.igs.mha, .seq.mha, .mhd), frame by frame.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// Streams the frames of a PLUS sequence metafile (FORMATS.md). Tools are the
/// transform fields of the first frame (`StylusToTrackerTransform` gives the
/// pose name `StylusToTracker`; an old-style field holding 16 numbers keeps its
/// own name); a tool absent from a later frame is kMissing there. Statuses
/// other than OK give kInvalid; OK poses pass pivotal::sanitizePose. The header
/// ends at `ElementDataFile`: image bytes after it are never read. A file cut
/// short by a crash yields its complete frames and a warning.
class PlusSequenceReader final : public FrameSource {
 public:
  /// Opens the file and reads up to the end of the first frame to learn the
  /// tools. Throws InputError naming file (and line) for unreadable input.
  explicit PlusSequenceReader(const std::string& path);
  ~PlusSequenceReader() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override;
  bool next(Frame& frame) override;
  [[nodiscard]] std::vector<std::string> warnings() const override;
  [[nodiscard]] std::string describe() const override;
  /// The last number of DimSize, when the header has one.
  [[nodiscard]] std::optional<std::int64_t> declaredFrames() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io
