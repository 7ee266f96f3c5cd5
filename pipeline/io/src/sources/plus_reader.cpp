#include "pivotal/io/plus_reader.h"

#include <algorithm>
#include <cmath>

#include "pivotal/io/error.h"
#include "plus_fields.h"
#include "plus_frames.h"
#include "text_scan.h"

namespace pivotal::io {

using detail::FieldKind;
using detail::FieldSpec;
using detail::FrameFieldLine;
using detail::SplitResult;

using detail::HeldField;

struct PlusSequenceReader::Impl {
  std::string path;
  detail::LineReader lines;
  std::vector<std::string> tools;
  std::vector<FieldSpec> fields;  // frame 0's fields in file order
  std::vector<std::string> warnings;
  std::optional<std::int64_t> declared;
  std::unique_ptr<detail::PlusFrameAssembler> frames;
  std::size_t taken = 0;  // frames of the current batch handed out
  std::int64_t emitted = 0;
  bool timed_field = false;
  bool element_data = false;      // ElementDataFile reached: the data is over
  bool done = false;              // nothing more to read
  bool noted = false;             // next() has reported the end
  std::int64_t cut_line = 0;      // an unterminated last line, not used
  std::int64_t dropped_line = 0;  // first line of an incomplete last frame, dropped

  [[noreturn]] void fail(std::int64_t line, const std::string& what) const { throwInputError(path, line, what); }

  // Nothing more is read: with ElementDataFile reached, the image bytes after
  // it are left alone (and the read-ahead stops).
  void stopReading(bool at_element_data) {
    element_data = element_data || at_element_data;
    done = true;
    lines.close();
  }

  void feedLine(std::string_view line, std::int64_t line_no) {
    try {
      if (!frames->feed(line, line_no)) stopReading(true);
    } catch (const detail::LineError& e) {
      fail(e.line, e.what());
    }
  }

  void readDimSize(std::string_view value) {
    double dims[8];
    const detail::NumberList n = detail::parseNumbers(value, dims, 8, false);
    const double d = n.count > 0 && n.count <= 8 ? dims[n.count - 1] : -1.0;
    // Advisory only (FORMATS.md: stale after a crash): never used to size memory.
    if (n.bad.empty() && d >= 0.0 && d < 9e18 && d == std::floor(d)) {
      declared = static_cast<std::int64_t>(d);
    } else {
      warnings.push_back(path + ":" + std::to_string(lines.lineNumber()) + ": DimSize '" + std::string(value) +
                         "' ignored (no frame count in it)");
    }
  }

  void readHeader();
  void readBlock();
  bool next(Frame& out);
  [[nodiscard]] std::string endNote() const;
};

// Header lines up to the first frame and the lines of frame 0 are read one by
// one; frame 0 decides the fields, then its lines are replayed.
void PlusSequenceReader::Impl::readHeader() {
  if (lines.fileSize() == 0) fail(0, "empty file");
  std::vector<HeldField> held;  // frame 0
  std::int64_t first = -1;
  std::string_view line, pending;
  std::int64_t pending_line = 0;
  while (lines.next(line)) {
    if (!lines.lastLineTerminated() && !detail::startsWith(line, "ElementDataFile")) {
      cut_line = lines.lineNumber();  // cut by a crash: not used
      break;
    }
    if (line.empty()) continue;
    FrameFieldLine f;
    const SplitResult split = detail::splitFrameField(line, f);
    if (split == SplitResult::kMalformed)
      fail(lines.lineNumber(), "malformed frame field (expected Seq_FrameNNNN_Name = value)");
    if (split == SplitResult::kOk) {
      if (first < 0) first = f.number;
      if (f.number < first) fail(lines.lineNumber(), "frame numbers go backwards");
      if (f.number > first) {
        pending = line;
        pending_line = lines.lineNumber();
        break;
      }
      for (const HeldField& h : held)
        if (h.name == f.name)
          fail(lines.lineNumber(), "field " + h.name + " appears twice in frame " + std::to_string(f.number));
      held.push_back({std::string(line), std::string(f.name), std::string(f.value), lines.lineNumber()});
      continue;
    }
    std::string_view key, value;
    if (!detail::splitKeyValue(line, key, value))
      fail(lines.lineNumber(), "expected a 'Key = Value' header line: not a PLUS sequence metafile?");
    if (key == "ElementDataFile") {
      element_data = true;
      break;
    }
    if (key == "DimSize") readDimSize(value);
  }
  fields = detail::classifyFields(held, tools);
  timed_field =
      std::any_of(fields.begin(), fields.end(), [](const FieldSpec& f) { return f.kind == FieldKind::kTimestamp; });
  frames = std::make_unique<detail::PlusFrameAssembler>(&fields, tools.size());
  for (const HeldField& h : held) feedLine(h.text, h.line);
  if (pending_line > 0) {
    feedLine(pending, pending_line);  // completes frame 0
  } else {
    frames->finish(false);  // the data ended within frame 0: complete by definition
    stopReading(false);
  }
}

// Parses the next block of lines into a batch of frames.
void PlusSequenceReader::Impl::readBlock() {
  frames->clearOutput();
  taken = 0;
  std::string_view block;
  const std::int64_t base = lines.lineNumber() + 1;
  if (!lines.nextBlock(block)) {
    // End of file without ElementDataFile: a frame in progress counts only
    // with every field frame 0 had (the recording may stop mid-frame).
    const std::int64_t at = frames->progressLine();
    if (frames->inFrame() && !frames->finish(true)) dropped_line = at;
    stopReading(false);
    return;
  }
  if (!lines.lastLineTerminated()) {
    // A last line without newline was cut by a crash (its last number may be
    // cut too), unless it is the closing ElementDataFile line.
    const std::size_t nl = block.rfind('\n');
    const std::size_t tail = nl == std::string_view::npos ? 0 : nl + 1;
    if (!detail::startsWith(detail::trim(block.substr(tail)), "ElementDataFile")) {
      block = block.substr(0, tail);
      cut_line = base + static_cast<std::int64_t>(std::count(block.begin(), block.end(), '\n'));
    }
  }
  try {
    if (!frames->feedBlock(block, base)) {
      frames->finish(false);
      stopReading(true);
    }
  } catch (const detail::LineError& e) {
    fail(e.line, e.what());
  }
  lines.countLines(frames->linesFed());
}

bool PlusSequenceReader::Impl::next(Frame& out) {
  while (taken == frames->count()) {
    if (done) {
      noted = true;
      return false;
    }
    readBlock();
  }
  std::swap(out, frames->frame(taken));
  if (!frames->timed(taken)) out.timestamp_s = static_cast<double>(emitted);
  ++taken;
  out.index = emitted++;
  return true;
}

std::string PlusSequenceReader::Impl::endNote() const {
  std::string note;
  if (cut_line > 0) note += "; its last line (" + std::to_string(cut_line) + ") was cut off and ignored";
  if (dropped_line > 0)
    note += "; the incomplete last frame (from line " + std::to_string(dropped_line) + ") was dropped";
  const std::string n = std::to_string(emitted);
  const std::string n_frames = n + (emitted == 1 ? " frame" : " frames");
  if (!element_data) {
    const std::string ends = declared ? n + " of " + std::to_string(*declared) + " declared frames" : n_frames;
    return path + ": ends after " + ends + " (no ElementDataFile line: the recording was cut short); recovered " + n +
           note;
  }
  if (declared && *declared != emitted)
    return path + ": holds " + n_frames + " but its DimSize declares " + std::to_string(*declared);
  return {};
}

PlusSequenceReader::PlusSequenceReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->lines.open(path);
  impl_->readHeader();
}

PlusSequenceReader::~PlusSequenceReader() = default;

const std::vector<std::string>& PlusSequenceReader::tools() const { return impl_->tools; }
bool PlusSequenceReader::next(Frame& frame) { return impl_->next(frame); }
std::optional<std::int64_t> PlusSequenceReader::declaredFrames() const { return impl_->declared; }

std::vector<std::string> PlusSequenceReader::warnings() const {
  const Impl& m = *impl_;
  std::vector<std::string> out = m.warnings;
  for (const detail::UnknownField& u : m.frames->unknownFields())
    out.push_back(m.path + ":" + std::to_string(u.line) + ": field " + u.name + " is not in the first frame; ignored");
  if (m.noted) {
    std::string end = m.endNote();
    if (!end.empty()) out.push_back(std::move(end));
  }
  return out;
}

std::string PlusSequenceReader::describe() const {
  const Impl& m = *impl_;
  std::string d = "PLUS sequence metafile " + m.path + " (" + std::to_string(m.tools.size()) +
                  (m.tools.size() == 1 ? " tool" : " tools");
  if (m.declared) d += ", " + std::to_string(*m.declared) + " frames declared";
  if (!m.timed_field && !m.fields.empty()) d += "; no Timestamp field: time = frame index [s]";
  return d + ")";
}

}  // namespace pivotal::io
