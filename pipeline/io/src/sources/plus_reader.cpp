#include "pivotal/io/plus_reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>

#include "chunk_pipeline.h"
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
using detail::LineError;
using detail::PlusFrameAssembler;

namespace {

// A piece of a large file parsed on a worker thread. Its first lines, up to
// the first frame field of another frame than the piece's first one (the
// head), may continue the frame of the piece before: the reader feeds them
// to that frame itself. The rest (the body) starts a frame, which a new
// assembler parses as the reader would. Lines count from 1 at the piece's
// first line.
struct PlusChunk final : detail::TextChunk {
  PlusChunk(const std::vector<FieldSpec>* fields, std::size_t tools)
      : body(std::make_unique<PlusFrameAssembler>(fields, tools)) {}

  std::unique_ptr<PlusFrameAssembler> body;
  std::size_t head_bytes = 0;
  std::int64_t head_lines = 0;
  std::int64_t lines = 0;         // lines of the piece, when it was parsed to its end
  std::int64_t body_number = -1;  // the frame number the body starts with (-1: no body)
  std::int64_t cut_line = 0;      // an unterminated last line, not used
  bool ended = false;             // the body reached ElementDataFile
  bool failed = false;            // the body failed at error_line
  std::int64_t error_line = 0;
  std::string error;

  void parse() override {
    body->reset();
    failed = ended = false;
    body_number = -1;
    cut_line = head_lines = lines = 0;
    std::string_view text = this->text();
    if (!terminated()) {  // as readBlock: a last line cut by a crash, unless ElementDataFile
      const std::size_t nl = text.rfind('\n');
      const std::size_t tail = nl == std::string_view::npos ? 0 : nl + 1;
      if (!detail::startsWith(detail::trim(text.substr(tail)), "ElementDataFile")) {
        text = text.substr(0, tail);
        cut_line = 1 + static_cast<std::int64_t>(std::count(text.begin(), text.end(), '\n'));
      }
    }
    const char* p = text.data();
    const char* const end = p + text.size();
    std::int64_t first = -1;
    while (p < end) {
      const detail::PieceLine l = detail::pieceLine(p, end);
      FrameFieldLine f;
      if (detail::splitFrameField(l.line, f) == SplitResult::kOk) {
        if (first < 0) {
          first = f.number;
        } else if (f.number != first) {
          body_number = f.number;
          break;
        }
      }
      ++head_lines;
      p = l.next;
    }
    head_bytes = static_cast<std::size_t>(p - text.data());
    lines = head_lines;
    if (body_number < 0) return;
    try {
      if (!body->feedBlock(text.substr(head_bytes), head_lines + 1)) {
        body->finish(false);
        ended = true;
      }
      lines += body->linesFed();
    } catch (const LineError& e) {
      failed = true;
      error_line = e.line;
      error = e.what();
    }
  }
};

}  // namespace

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

  detail::PieceFrames pieces;                       // the parallel parse of a large file
  std::unique_ptr<detail::ChunkPipeline> pipeline;  // last: its threads stop first

  [[noreturn]] void fail(std::int64_t line, const std::string& what) const { throwInputError(path, line, what); }

  // Nothing more is read: with ElementDataFile reached, the image bytes after
  // it are left alone (and the read-ahead stops).
  void stopReading(bool at_element_data) {
    element_data = element_data || at_element_data;
    done = true;
    pipeline.reset();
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
  void readPiece();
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
  if (!pieces.checked) {
    pieces.checked = true;
    pipeline = detail::startChunkPipeline(lines, [this] { return std::make_unique<PlusChunk>(&fields, tools.size()); });
    if (pipeline) {
      pieces.next = std::make_unique<PlusFrameAssembler>(&fields, tools.size());
      pieces.lines_done = lines.lineNumber();
    }
  }
  frames->clearOutput();
  taken = 0;
  if (pipeline) {
    readPiece();
    return;
  }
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

// The next piece parsed by the pipeline: its head completes the frame in
// progress, as readBlock would, then its body's frames follow. Errors and
// unknown fields come in the order of the file: the head's, a frame number
// going backwards where the body starts, then the body's.
void PlusSequenceReader::Impl::readPiece() {
  auto* c = static_cast<PlusChunk*>(pipeline->next(pieces.lines_done));
  const std::int64_t offset = pieces.current_offset;
  if (c == nullptr) {  // end of file without ElementDataFile, as in readBlock
    const std::int64_t at = frames->progressLine() + offset;
    if (frames->inFrame() && !frames->finish(true)) dropped_line = at;
    stopReading(false);
    return;
  }
  if (c->exception()) std::rethrow_exception(c->exception());
  const std::int64_t base = pieces.lines_done;
  if (c->cut_line > 0) cut_line = base + c->cut_line;
  try {
    if (!frames->feedBlock(c->text().substr(0, c->head_bytes), base + 1 - offset)) {
      frames->finish(false);
      pieces.takeUnknown(*frames, offset);
      stopReading(true);
      return;
    }
  } catch (const LineError& e) {
    pieces.takeUnknown(*frames, offset);
    fail(e.line + offset, e.what());
  }
  pieces.takeUnknown(*frames, offset);
  pieces.lines_done = base + c->lines;
  if (c->body_number < 0) return;  // the frame in progress goes on
  pieces.startBody(*frames, c->body_number, base + c->head_lines + 1, path);
  pieces.takeUnknown(*c->body, base);
  if (c->failed) fail(base + c->error_line, c->error);
  pieces.queueBody(c->body, base);
  if (c->ended) stopReading(true);
}

bool PlusSequenceReader::Impl::next(Frame& out) {
  while (taken == frames->count()) {
    if (pieces.switchTo(frames)) {
      taken = 0;
      continue;
    }
    if (done) {
      noted = true;
      return false;
    }
    readBlock();
  }
  std::swap(out, frames->frame(taken));
  out.line += pieces.current_offset;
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
  m.pieces.unknownWarnings(m.path, *m.frames, out);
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
