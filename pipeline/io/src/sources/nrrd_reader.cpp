#include "pivotal/io/nrrd_reader.h"

#include <algorithm>
#include <cmath>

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
    if (kind == LineKind::kField) standardField(key, value);
    return true;
  }

  void standardField(std::string_view key, std::string_view value) {
    const std::string k = detail::toLower(key);
    if (k == "sizes") {
      double v[16];
      const detail::NumberList n = detail::parseNumbers(value, v, 16, false);
      if (!n.bad.empty() || n.count > 16) fail(lines.lineNumber(), "sizes: expected up to 16 numbers");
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

  const std::string& frameLine(std::string_view key, std::string_view value) {
    scratch.assign(key);
    scratch += " = ";
    scratch += value;
    return scratch;
  }

  void feed(const std::string& text, std::int64_t line_no) {
    try {
      frames->feed(text, line_no);
    } catch (const detail::LineError& e) {
      fail(e.line, e.what());
    }
  }

  // The header is over: at the blank line every frame is complete; at the end
  // of the file a detached header is complete too, an attached one was cut.
  void end(bool blank) {
    header_end = blank || !data_file.empty();
    const std::int64_t at = frames->progressLine();
    if (frames->inFrame() && !frames->finish(!header_end)) dropped_line = at;
    done = true;
    lines.close();  // the image data after the header is never read
  }

  void open();
  bool next(Frame& out);
};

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
    const std::string& text = frameLine(key, value);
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
    if (done) {
      noted = true;
      return false;
    }
    frames->clearOutput();
    taken = 0;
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
        feed(frameLine(key, value), lines.lineNumber());
    }
  }
  std::swap(out, frames->frame(taken));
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
  for (const detail::UnknownField& u : m.frames->unknownFields())
    out.push_back(m.path + ":" + std::to_string(u.line) + ": field " + u.name + " is not in the first frame; ignored");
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
