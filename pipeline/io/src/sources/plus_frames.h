#pragma once
// Assembling PLUS frames from frame field lines, a block of lines at a time,
// into a batch of complete frames that the reader hands out.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pivotal/io/frame_source.h"
#include "plus_fields.h"

namespace pivotal::io::detail {

/// A parse error at a line; the reader turns it into "FILE:LINE: WHAT" once
/// it knows where the piece of text started.
struct LineError : std::runtime_error {
  LineError(std::int64_t at, const std::string& what) : std::runtime_error(what), line(at) {}
  std::int64_t line;
};

/// A frame field line of frame 0 kept until the field kinds are known.
struct HeldField {
  std::string text, name, value;
  std::int64_t line = 0;
};

/// Field kinds from frame 0 (FORMATS.md): `<Pose>Transform` and
/// `<Pose>TransformStatus` name a tool's pose; old files write a transform
/// without the suffix (recognized by its 16 numbers) and `<Pose>Status`.
/// Tools found are appended to `tools`. Shared by the .mha and .seq.nrrd readers.
std::vector<FieldSpec> classifyFields(const std::vector<HeldField>& held, std::vector<std::string>& tools);

/// A field of a later frame that frame 0 did not have (ignored, reported once).
struct UnknownField {
  std::string name;
  std::int64_t line = 0;
};

class PlusFrameAssembler {
 public:
  PlusFrameAssembler(const std::vector<FieldSpec>* fields, std::size_t tools) : fields_(fields), tools_(tools) {}

  /// Feeds one line (trimmed on the right), numbered `line_no`. Returns false
  /// when it is the ElementDataFile line, which ends the data. Throws LineError.
  bool feed(std::string_view line, std::int64_t line_no);
  /// Feeds one frame field, split (feed's work after splitFrameField).
  void feedField(const FrameFieldLine& f, std::int64_t line_no);
  /// Feeds every line of `text`; the first is numbered `first_line`. Stops
  /// after ElementDataFile (returns false). linesFed() counts what it took.
  bool feedBlock(std::string_view text, std::int64_t first_line);

  /// Completes the frame in progress, if any, into the output. With
  /// `require_all`, a frame lacking any field of frame 0 is dropped instead
  /// (false is returned).
  bool finish(bool require_all);

  /// Empties the output (its frames are kept for reuse), keeping the frame in
  /// progress.
  void clearOutput() {
    count_ = 0;
    lines_fed_ = 0;
  }

  /// Back to the state of a new assembler (its storage kept), for the next
  /// piece of a file parsed in parallel.
  void reset() {
    number_ = -1;
    clearOutput();
    unknown_.clear();
  }
  void clearUnknown() { unknown_.clear(); }

  [[nodiscard]] bool inFrame() const { return number_ >= 0; }
  [[nodiscard]] std::int64_t frameNumber() const { return number_; }       ///< of the frame in progress
  [[nodiscard]] std::int64_t progressLine() const { return frame_.line; }  ///< first line of the frame in progress
  [[nodiscard]] std::int64_t linesFed() const { return lines_fed_; }

  /// Output: complete frames in order; `timed` says whether a frame had a
  /// Timestamp field. Frame::index is left for the reader to set. Unknown
  /// fields accumulate over the whole file.
  [[nodiscard]] std::size_t count() const { return count_; }
  Frame& frame(std::size_t i) { return out_[i]; }
  [[nodiscard]] bool timed(std::size_t i) const { return out_timed_[i] != 0; }
  [[nodiscard]] const std::vector<UnknownField>& unknownFields() const { return unknown_; }

 private:
  void startFrame(std::int64_t number, std::int64_t line_no);
  void field(const FrameFieldLine& f, std::int64_t line_no);
  std::size_t findField(std::string_view name) const;

  const std::vector<FieldSpec>* fields_;
  std::size_t tools_;

  // The frame in progress.
  Frame frame_;
  std::int64_t number_ = -1;
  std::size_t cursor_ = 0;
  std::size_t fields_seen_ = 0;
  bool have_time_ = false;
  std::vector<std::uint8_t> seen_, have_pose_, source_ok_;

  // Output.
  std::vector<Frame> out_;
  std::vector<std::uint8_t> out_timed_;
  std::size_t count_ = 0;
  std::vector<UnknownField> unknown_;
  std::int64_t lines_fed_ = 0;
};

/// What a reader keeps while a PLUS recording is parsed in pieces (.mha and
/// .seq.nrrd, on the threads of a ChunkPipeline). The reader's own assembler
/// (`current`) holds the frame that runs on into the next piece, its line
/// numbers counted after current_offset; `next` is the body of the piece
/// taken last, whose frames come after those of `current`. Unknown fields
/// are gathered in file order, once each, with their lines in the file.
struct PieceFrames {
  std::unique_ptr<PlusFrameAssembler> next;
  std::int64_t current_offset = 0, next_offset = 0;
  bool switch_pending = false;
  bool checked = false;         // the choice of the parallel parse was made
  std::int64_t lines_done = 0;  // the last line of the pieces taken so far
  std::vector<UnknownField> unknown;

  /// Moves the unknown fields of `a` (lines counted after `offset`) here.
  void takeUnknown(PlusFrameAssembler& a, std::int64_t offset);
  /// Where a piece's body starts (its first frame number `number`, at `line`
  /// in the file): a frame number going backwards is the reader's error, as
  /// PlusFrameAssembler::feed says it; else the frame in progress is complete.
  void startBody(PlusFrameAssembler& current, std::int64_t number, std::int64_t line, const std::string& path) const;
  /// A piece's body (lines counted after `offset`) becomes `next`; the piece
  /// keeps the assembler `next` held, for its next parse.
  void queueBody(std::unique_ptr<PlusFrameAssembler>& body, std::int64_t offset);
  /// Once `current`'s frames are handed out: the body's follow (true), or
  /// there is none.
  bool switchTo(std::unique_ptr<PlusFrameAssembler>& current);
  /// "FILE:LINE: field NAME is not in the first frame; ignored", for those
  /// gathered and those of `current` not yet gathered.
  void unknownWarnings(const std::string& path, const PlusFrameAssembler& current, std::vector<std::string>& out) const;
};

}  // namespace pivotal::io::detail
