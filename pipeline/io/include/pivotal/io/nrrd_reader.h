#pragma once
// Reading PLUS sequences saved as NRRD (.seq.nrrd), frame by frame.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// Streams the tracking frames of a PLUS .seq.nrrd (FORMATS.md): a `NRRD000N`
/// magic line, standard `field: value` lines (`sizes:`, `kinds:` whose
/// `list`/`time` axis gives the declared frame count, advisory only;
/// `encoding:`; `data file:` for detached data) and PLUS per-frame fields as
/// `Seq_FrameNNNN_<Field>:=value`, read with the same field rules as the
/// .mha reader (tools from frame 0, statuses, timestamps). The header ends at
/// the first blank line; the image data after it (raw or gzip, attached or
/// detached) is never read nor decompressed. A header cut short by a crash
/// yields its complete frames and a warning.
class NrrdSequenceReader final : public FrameSource {
 public:
  /// Opens the file and reads up to the end of the first frame to learn the
  /// tools. Throws InputError naming file (and line) for unreadable input.
  explicit NrrdSequenceReader(const std::string& path);
  ~NrrdSequenceReader() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override;
  bool next(Frame& frame) override;
  [[nodiscard]] std::vector<std::string> warnings() const override;
  [[nodiscard]] std::string describe() const override;
  /// The size of the `list`/`time` axis, when `kinds:` names one.
  [[nodiscard]] std::optional<std::int64_t> declaredFrames() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io
