#include "pivotal/io/nrrd_reader.h"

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

using detail::HeldField;

namespace {

// What one NRRD header line is (FORMATS.md: `field: value`, PLUS's
// `key:=value`, the first blank line ends the header).
enum class LineKind { kEnd, kComment, kField, kKeyValue, kMalformed };

LineKind split(std::string_view line, std::string_view& key, std::string_view& value) {
  if (line.empty()) return LineKind::kEnd;
  if (line.front() == '#') return LineKind::kComment;
  const std::size_t colon = line.find(':');
  if (colon == std::string_view::npos || colon + 1 >= line.size()) return LineKind::kMalformed;
  key = detail::trim(line.substr(0, colon));
  const bool kv = line[colon + 1] == '=';
  value = detail::trim(line.substr(colon + (kv ? 2 : 1)));
  return kv ? LineKind::kKeyValue : LineKind::kField;
}

// A `Seq_FrameNNNN_Name:=value` field as the frame assembler reads it.
const std::string& frameLine(std::string_view key, std::string_view value, std::string& scratch) {
  scratch.assign(key);
  scratch += " = ";
  scratch += value;
  return scratch;
}

// A `Seq_FrameNNNN_Name:=value` field into `a`, as feed(frameLine(...))
// takes it, without writing the line when it need not be.
void feedFrameField(detail::PlusFrameAssembler& a, std::string_view key, std::string_view value, std::int64_t line_no,
                    std::string& scratch) {
  detail::FrameFieldLine f;
  if (detail::splitFrameField(key, value, f, scratch) != detail::SplitResult::kOk) {
    a.feed(frameLine(key, value, scratch), line_no);  // its error, or a line that is no frame field
    return;
  }
  a.feedField(f, line_no);
}

// A piece of a large .seq.nrrd header parsed on a worker thread, as
// PlusChunk in plus_reader.cpp: its head (up to the first frame field of
// another frame than its first one) may continue the frame before; its
// body, parsed by a new assembler, runs up to the first line that is
// anything but a frame field, a comment or another `key:=value` (a blank
// line, a `field: value`, a malformed or overlong line, a cut-off last
// line): from there on (the tail), and for the head, the reader reads the
// lines itself. Lines count from 1 at the piece's first line.
struct NrrdChunk final : detail::TextChunk {
  NrrdChunk(const std::vector<detail::FieldSpec>* fields, std::size_t tools, std::size_t max_line_)
      : body(std::make_unique<detail::PlusFrameAssembler>(fields, tools)), max_line(max_line_) {}

  std::unique_ptr<detail::PlusFrameAssembler> body;
  std::size_t max_line;
  std::size_t head_bytes = 0, tail_at = 0;  // the body is text()[head_bytes, tail_at)
  std::int64_t head_lines = 0, body_lines = 0;
  std::int64_t lines = 0;         // of the piece
  std::int64_t body_number = -1;  // the frame number the body starts with (-1: no body)
  bool failed = false;            // the body failed at error_line
  std::int64_t error_line = 0;
  std::string error;
  std::string scratch;

  // Lines the body does not read.
  [[nodiscard]] bool special(const detail::PieceLine& l, LineKind kind) const {
    return l.raw > max_line || (l.next == text().data() + text().size() && !terminated() && !l.line.empty()) ||
           kind == LineKind::kEnd || kind == LineKind::kField || kind == LineKind::kMalformed;
  }

  void parse() override {
    body->reset();
    failed = false;
    body_number = -1;
    head_lines = body_lines = lines = 0;
    const std::string_view text = this->text();
    const char* p = text.data();
    const char* const end = p + text.size();
    std::int64_t first = -1;
    std::string_view key, value;
    for (; p < end; ++head_lines) {
      const detail::PieceLine l = detail::pieceLine(p, end);
      const LineKind kind = split(l.line, key, value);
      if (special(l, kind)) break;
      detail::FrameFieldLine f;
      if (kind == LineKind::kKeyValue && detail::startsWith(key, detail::kFramePrefix) &&
          detail::splitFrameField(key, value, f, scratch) == detail::SplitResult::kOk) {
        if (first < 0) {
          first = f.number;
        } else if (f.number != first) {
          body_number = f.number;
          break;
        }
      }
      p = l.next;
    }
    head_bytes = static_cast<std::size_t>(p - text.data());
    if (body_number < 0) {  // no body: the rest is the reader's
      lines = head_lines + countLines(text.substr(head_bytes));
      head_bytes = tail_at = text.size();
      return;
    }
    std::int64_t line_no = head_lines;
    while (p < end) {
      const detail::PieceLine l = detail::pieceLine(p, end);
      const LineKind kind = split(l.line, key, value);
      if (special(l, kind)) break;
      ++line_no;
      p = l.next;
      if (kind == LineKind::kKeyValue && detail::startsWith(key, detail::kFramePrefix)) {
        try {
          feedFrameField(*body, key, value, line_no, scratch);
        } catch (const detail::LineError& e) {
          failed = true;
          error_line = e.line;
          error = e.what();
          return;
        }
      }
    }
    tail_at = static_cast<std::size_t>(p - text.data());
    body_lines = line_no - head_lines;
    lines = line_no + countLines(text.substr(tail_at));
  }

  static std::int64_t countLines(std::string_view t) {
    return static_cast<std::int64_t>(std::count(t.begin(), t.end(), '\n')) + (!t.empty() && t.back() != '\n' ? 1 : 0);
  }
};

}  // namespace

struct NrrdSequenceReader::Impl {
  std::string path;
  detail::LineReader lines;
  std::vector<std::string> tools;
  std::vector<detail::FieldSpec> fields;
  std::vector<std::string> warnings;
  std::vector<double> sizes;
  std::vector<std::string> kinds;
  std::string encoding = "raw", data_file;
  std::unique_ptr<detail::PlusFrameAssembler> frames;
  std::string scratch;  // a `key:=value` frame field rewritten as `key = value`
  std::size_t taken = 0;
  std::int64_t emitted = 0;
  bool timed_field = false;
  bool header_end = false;  // the blank line (or a detached header's end) was reached
  bool done = false;
  bool noted = false;
  std::int64_t cut_line = 0, dropped_line = 0;
  detail::PieceFrames pieces;                       // the parallel parse of a large file
  std::unique_ptr<detail::ChunkPipeline> pipeline;  // last: its threads stop first

  [[noreturn]] void fail(std::int64_t line, const std::string& what) const { throwInputError(path, line, what); }

  // The next header line, classified; false at the end of the file. A last
  // line cut off by the end of the file is not used.
  bool nextLine(LineKind& kind, std::string_view& key, std::string_view& value) {
    std::string_view line;
    if (!lines.next(line)) return false;
    if (!lines.lastLineTerminated() && !line.empty()) {
      cut_line = lines.lineNumber();
      return false;
    }
    kind = split(line, key, value);
    if (kind == LineKind::kMalformed)
      fail(lines.lineNumber(), "expected 'field: value' or 'key:=value': not a NRRD header line");
    if (kind == LineKind::kField) standardField(key, value, lines.lineNumber());
    return true;
  }

  void standardField(std::string_view key, std::string_view value, std::int64_t line_no) {
    const std::string k = detail::toLower(key);
    if (k == "sizes") {
      double v[16];
      const detail::NumberList n = detail::parseNumbers(value, v, 16, false);
      if (!n.bad.empty() || n.count > 16) fail(line_no, "sizes: expected up to 16 numbers");
      sizes.assign(v, v + n.count);
    } else if (k == "kinds") {
      kinds.clear();
      std::string_view rest = value;
      while (!rest.empty() && kinds.size() < 16) {
        const std::size_t sp = rest.find_first_of(" \t");
        kinds.push_back(detail::toLower(rest.substr(0, sp)));
        rest = sp == std::string_view::npos ? std::string_view() : detail::trim(rest.substr(sp));
      }
    } else if (k == "encoding") {
      encoding = detail::toLower(value);
    } else if (k == "data file" || k == "datafile") {
      data_file = std::string(value);
    }
  }

  // Feeds a frame field line to `a`, whose lines count after `offset`.
  void feed(detail::PlusFrameAssembler& a, std::int64_t offset, const std::string& text, std::int64_t line_no) {
    try {
      a.feed(text, line_no - offset);
    } catch (const detail::LineError& e) {
      fail(e.line + offset, e.what());
    }
  }
  void feed(const std::string& text, std::int64_t line_no) { feed(*frames, 0, text, line_no); }
  // The same for a `key:=value` frame field, split.
  void feed(detail::PlusFrameAssembler& a, std::int64_t offset, std::string_view key, std::string_view value,
            std::int64_t line_no) {
    try {
      feedFrameField(a, key, value, line_no - offset, scratch);
    } catch (const detail::LineError& e) {
      fail(e.line + offset, e.what());
    }
  }

  // The header is over: at the blank line every frame is complete; at the end
  // of the file a detached header is complete too, an attached one was cut.
  void end(bool blank, detail::PlusFrameAssembler& a, std::int64_t offset) {
    header_end = blank || !data_file.empty();
    const std::int64_t at = a.progressLine() + offset;
    if (a.inFrame() && !a.finish(!header_end)) dropped_line = at;
    done = true;
    lines.close();  // the image data after the header is never read
  }
  void end(bool blank) { end(blank, *frames, pieces.current_offset); }

  // Lines of a piece read here, as nextLine and next() read them, into `a`;
  // `first` is the line number of the first. False once the header ended.
  bool readLines(std::string_view text, bool unterminated, std::int64_t first, detail::PlusFrameAssembler& a,
                 std::int64_t offset) {
    const char* p = text.data();
    const char* const end_of_text = p + text.size();
    for (std::int64_t line_no = first; p < end_of_text; ++line_no) {
      const detail::PieceLine l = detail::pieceLine(p, end_of_text);
      p = l.next;
      if (l.raw > lines.maxLine()) fail(line_no, detail::longLineMessage());
      if (p == end_of_text && unterminated && !l.line.empty()) {
        cut_line = line_no;
        end(false, a, offset);
        return false;
      }
      std::string_view key, value;
      const LineKind kind = split(l.line, key, value);
      if (kind == LineKind::kMalformed)
        fail(line_no, "expected 'field: value' or 'key:=value': not a NRRD header line");
      if (kind == LineKind::kField) standardField(key, value, line_no);
      if (kind == LineKind::kEnd) {
        end(true, a, offset);
        return false;
      }
      if (kind == LineKind::kKeyValue && detail::startsWith(key, detail::kFramePrefix))
        feed(a, offset, key, value, line_no);
    }
    return true;
  }

  void startPipeline();
  void readPiece();
  void open();
  bool next(Frame& out);
};

void NrrdSequenceReader::Impl::startPipeline() {
  pieces.checked = true;
  pipeline = detail::startChunkPipeline(
      lines, [this] { return std::make_unique<NrrdChunk>(&fields, tools.size(), lines.maxLine()); });
  pieces.next = std::make_unique<detail::PlusFrameAssembler>(&fields, tools.size());
  pieces.lines_done = lines.lineNumber();
}

// The next piece parsed by the pipeline, in the order of the file: its head
// read here, into the frame in progress; the body's first frame number; the
// body's error, else its frames; then its tail, read here after them.
void NrrdSequenceReader::Impl::readPiece() {
  auto* c = static_cast<NrrdChunk*>(pipeline->next(pieces.lines_done));
  if (c == nullptr) {
    end(false);
    return;
  }
  if (c->exception()) std::rethrow_exception(c->exception());
  const std::int64_t base = pieces.lines_done;
  const std::string_view text = c->text();
  const bool unterminated = !c->terminated();
  pieces.lines_done = base + c->lines;
  const bool going_on = readLines(text.substr(0, c->head_bytes), unterminated && c->head_bytes == text.size(), base + 1,
                                  *frames, pieces.current_offset);
  pieces.takeUnknown(*frames, pieces.current_offset);
  if (going_on && c->body_number >= 0) {
    pieces.startBody(*frames, c->body_number, base + c->head_lines + 1, path);
    pieces.takeUnknown(*c->body, base);
    if (c->failed) fail(base + c->error_line, c->error);
    pieces.queueBody(c->body, base);
    readLines(text.substr(c->tail_at), unterminated, base + c->head_lines + c->body_lines + 1, *pieces.next,
              pieces.next_offset);
    pieces.takeUnknown(*pieces.next, pieces.next_offset);
  }
  if (done) pipeline.reset();  // the image data after the header is never read
}

// Header fields up to the first frame and the lines of frame 0 are held;
// frame 0 decides the fields (classifyFields), then its lines are replayed.
void NrrdSequenceReader::Impl::open() {
  lines.open(path);
  std::string_view magic;
  const auto digits = [](std::string_view d) {
    return !d.empty() && std::all_of(d.begin(), d.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (!lines.next(magic) || magic.size() != 8 || magic.compare(0, 4, "NRRD") != 0 || !digits(magic.substr(4)))
    fail(1, "expected the NRRD magic line (NRRD0004): not a .seq.nrrd file");
  std::vector<HeldField> held;
  std::int64_t first = -1, pending_line = 0;
  std::string pending;
  LineKind kind = LineKind::kEnd;
  std::string_view key, value;
  bool more = false;
  while ((more = nextLine(kind, key, value))) {
    if (kind == LineKind::kEnd) break;
    if (kind != LineKind::kKeyValue || !detail::startsWith(key, detail::kFramePrefix)) continue;
    const std::string& text = frameLine(key, value, scratch);
    detail::FrameFieldLine f;
    if (detail::splitFrameField(text, f) != detail::SplitResult::kOk)
      fail(lines.lineNumber(), "malformed frame field (expected Seq_FrameNNNN_Name:=value)");
    if (first < 0) first = f.number;
    if (f.number < first) fail(lines.lineNumber(), "frame numbers go backwards");
    if (f.number > first) {
      pending = text;
      pending_line = lines.lineNumber();
      break;
    }
    for (const HeldField& h : held)
      if (h.name == f.name)
        fail(lines.lineNumber(), "field " + h.name + " appears twice in frame " + std::to_string(f.number));
    held.push_back({text, std::string(f.name), std::string(f.value), lines.lineNumber()});
  }
  fields = detail::classifyFields(held, tools);
  timed_field = std::any_of(fields.begin(), fields.end(),
                            [](const detail::FieldSpec& s) { return s.kind == detail::FieldKind::kTimestamp; });
  frames = std::make_unique<detail::PlusFrameAssembler>(&fields, tools.size());
  for (const HeldField& h : held) feed(h.text, h.line);
  if (pending_line > 0) {
    feed(pending, pending_line);  // completes frame 0
  } else {
    end(more && kind == LineKind::kEnd);
  }
}

bool NrrdSequenceReader::Impl::next(Frame& out) {
  while (taken == frames->count()) {
    if (pieces.switchTo(frames)) {
      taken = 0;
      continue;
    }
    if (done) {
      noted = true;
      return false;
    }
    if (!pieces.checked) startPipeline();
    frames->clearOutput();
    taken = 0;
    if (pipeline) {
      readPiece();
      continue;
    }
    LineKind kind = LineKind::kEnd;
    std::string_view key, value;
    while (frames->count() == 0) {
      if (!nextLine(kind, key, value)) {
        end(false);
        break;
      }
      if (kind == LineKind::kEnd) {
        end(true);
        break;
      }
      if (kind == LineKind::kKeyValue && detail::startsWith(key, detail::kFramePrefix))
        feed(*frames, 0, key, value, lines.lineNumber());
    }
  }
  std::swap(out, frames->frame(taken));
  out.line += pieces.current_offset;
  if (!frames->timed(taken)) out.timestamp_s = static_cast<double>(emitted);
  ++taken;
  out.index = emitted++;
  return true;
}

NrrdSequenceReader::NrrdSequenceReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->open();
}

NrrdSequenceReader::~NrrdSequenceReader() = default;

const std::vector<std::string>& NrrdSequenceReader::tools() const { return impl_->tools; }
bool NrrdSequenceReader::next(Frame& frame) { return impl_->next(frame); }

std::optional<std::int64_t> NrrdSequenceReader::declaredFrames() const {
  const Impl& m = *impl_;
  for (std::size_t i = 0; i < m.kinds.size() && i < m.sizes.size(); ++i)
    if ((m.kinds[i] == "list" || m.kinds[i] == "time") && m.sizes[i] >= 0 && m.sizes[i] < 9e18 &&
        m.sizes[i] == std::floor(m.sizes[i]))
      return static_cast<std::int64_t>(m.sizes[i]);
  return std::nullopt;
}

std::vector<std::string> NrrdSequenceReader::warnings() const {
  const Impl& m = *impl_;
  std::vector<std::string> out = m.warnings;
  m.pieces.unknownWarnings(m.path, *m.frames, out);
  if (!m.noted) return out;
  const std::string n = std::to_string(m.emitted);
  const auto declared = declaredFrames();
  std::string note;
  if (m.cut_line > 0) note += "; its last line (" + std::to_string(m.cut_line) + ") was cut off and ignored";
  if (m.dropped_line > 0)
    note += "; the incomplete last frame (from line " + std::to_string(m.dropped_line) + ") was dropped";
  if (!m.header_end) {
    out.push_back(m.path + ": header ends after " + n +
                  (declared ? " of " + std::to_string(*declared) + " declared" : "") +
                  " frames without the blank line that closes it (cut short); recovered " + n + note);
  } else if (declared && *declared != m.emitted) {
    out.push_back(m.path + ": holds " + n + " frames but its sizes declare " + std::to_string(*declared));
  }
  return out;
}

std::string NrrdSequenceReader::describe() const {
  const Impl& m = *impl_;
  std::string d = "PLUS sequence NRRD " + m.path + " (" + std::to_string(m.tools.size()) +
                  (m.tools.size() == 1 ? " tool" : " tools");
  if (const auto declared = declaredFrames()) d += ", " + std::to_string(*declared) + " frames declared";
  d += ", image data " + m.encoding + (m.data_file.empty() ? "" : " in " + m.data_file) + ", not read";
  if (!m.timed_field && !m.fields.empty()) d += "; no Timestamp field: time = frame index [s]";
  return d + ")";
}

}  // namespace pivotal::io
