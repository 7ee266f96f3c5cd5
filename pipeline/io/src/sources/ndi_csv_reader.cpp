#include "pivotal/io/ndi_csv_reader.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <exception>

#include "chunk_pipeline.h"
#include "ndi_csv_row.h"
#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

// Warnings about ports that were not in the first row stay bounded.
constexpr std::size_t kMaxUnknownPorts = 32;

std::string alnum(std::string_view text) {
  std::string out;
  for (const char c : text)
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')) out += c;
  return out;
}

// `Port01` from "0x01" or "1"; other port handles keep their letters and digits.
std::string portName(const std::string& port) {
  char* end = nullptr;
  const long n = std::strtol(port.c_str(), &end, 0);
  if (!port.empty() && end != nullptr && *end == '\0' && n >= 0 && n < 1000000) {
    const std::string digits = std::to_string(n);
    return "Port" + std::string(digits.size() < 2 ? 2 - digits.size() : 0, '0') + digits;
  }
  return "Port" + alnum(port);
}

std::size_t toolOf(const std::vector<std::string>& labels, std::string_view label, std::size_t expected) {
  if (expected < labels.size() && labels[expected] == label) return expected;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == label) return i;
  return labels.size();
}

// A row's poses by port label (`labels`: the first row's): `set(tool,
// sample)` for each, in the row's order; `unknown(label)` hears of a port
// not among them. Returns whether the row had a time, in `time` (DESIGN.md:
// without a time column, NDI poses pair by frame number).
template <class Set, class Unknown>
bool rowPoses(const std::vector<detail::NdiGroup>& groups, const detail::NdiGroupLayout& layout,
              const std::vector<std::string>& labels, double& time, Set&& set, Unknown&& unknown) {
  bool timed = false;
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const detail::NdiGroup& g = groups[k];
    const bool has = layout.time >= 0 ? g.has_time : g.has_frame;
    if (!timed && has) {
      time = layout.time >= 0 ? g.time_s : g.frame_number;
      timed = true;
    }
    const std::size_t t = toolOf(labels, g.label, k);
    if (t == labels.size()) {
      unknown(g.label);
      continue;
    }
    ToolSample sample;
    sample.status = g.status;
    sample.tracker_from_tool = g.tracker_from_tool;
    set(t, sample);
  }
  return timed;
}

// A piece of a large export parsed on a worker thread: every row is one
// frame, so a piece stands alone but for the time of rows without one, the
// frame index and the warnings, which the reader adds in order. A row keeps
// only the poses it has (a frame of every tool per row of a few bytes would
// let a piece's memory grow with the first row's tools); the reader makes
// the frame. Lines count from 1 at the piece's first line.
struct NdiChunk final : detail::TextChunk {
  struct Unknown {
    std::string label;
    std::int64_t line = 0;
  };

  NdiChunk(const detail::NdiGroupLayout* layout_, const std::vector<std::string>* labels_, std::size_t max_line_)
      : layout(layout_), labels(labels_), max_line(max_line_) {}

  const detail::NdiGroupLayout* layout;
  const std::vector<std::string>* labels;
  std::size_t max_line;
  struct ToolPose {
    std::size_t tool = 0;
    ToolSample sample;
  };
  struct Row {
    std::int64_t line = 0;
    double time = 0.0;
    bool timed = false;
    std::size_t first = 0, end = 0;  // its poses in `poses`
  };
  std::vector<Row> rows;  // reused
  std::vector<ToolPose> poses;
  std::size_t count = 0;
  std::vector<Unknown> unknown;  // first sight of each port not in the first row, at most kMaxUnknownPorts
  std::int64_t lines = 0;
  bool failed = false;  // at error_line, after the rows
  std::int64_t error_line = 0;
  std::string error;
  std::int64_t cut_line = 0;  // a last line cut off by the end of the file, not used
  std::string cut;            // why it does not parse
  std::vector<detail::NdiGroup> groups;

  void parse() override {
    count = 0;
    poses.clear();
    unknown.clear();
    lines = 0;
    failed = false;
    cut_line = 0;
    const std::string_view text = this->text();
    const char* p = text.data();
    const char* const end = p + text.size();
    while (p < end) {
      const detail::PieceLine l = detail::pieceLine(p, end);
      ++lines;
      if (l.raw > max_line) return fail(detail::longLineMessage());
      const std::string_view line = l.line;
      p = l.next;
      if (detail::trim(line).empty()) continue;
      try {
        detail::parseNdiRow(line, *layout, groups);
      } catch (const detail::NdiRowError& e) {
        if (p == end && !terminated()) {
          cut_line = lines;
          cut = e.what();
          return;
        }
        return fail(e.what());
      }
      if (count == rows.size()) rows.emplace_back();
      Row& row = rows[count++];
      row.line = lines;
      row.first = poses.size();
      row.timed = rowPoses(
          groups, *layout, *labels, row.time,
          [this](std::size_t t, const ToolSample& s) {
            poses.push_back({t, s});
          },
          [this](std::string_view label) {
            const auto same = [label](const Unknown& u) { return u.label == label; };
            if (unknown.size() < kMaxUnknownPorts && std::none_of(unknown.begin(), unknown.end(), same))
              unknown.push_back({std::string(label), lines});
          });
      row.end = poses.size();
    }
  }

  void fail(const std::string& what) {
    failed = true;
    error_line = lines;
    error = what;
  }
};

}  // namespace

std::string ndiPoseName(const std::string& port_label) {
  const detail::NdiPortLabel label = detail::splitPortLabel(port_label);
  const std::string name = alnum(label.name);
  return (name.empty() ? portName(label.port) : name) + "ToTracker";
}

struct NdiCsvReader::Impl {
  std::string path;
  detail::LineReader lines;
  detail::NdiGroupLayout layout;
  std::vector<std::string> tools;
  std::vector<std::string> labels;  // port label of each tool, as in the file
  std::vector<detail::NdiGroup> groups;
  std::vector<std::string> unknown;  // port labels not in the first row
  std::vector<std::string> warnings;
  std::int64_t emitted = 0;
  double last_time = 0.0;
  bool have_row = false;  // the first row, read while opening, is still to be handed out
  std::int64_t row_line = 0;

  // The parallel parse of a large export (detail::ChunkPipeline).
  bool parallel_checked = false;
  bool ended = false;                               // the pipeline handed out its last piece
  NdiChunk* piece = nullptr;                        // the piece whose rows are handed out
  std::size_t taken = 0;                            // of its rows
  std::int64_t lines_done = 0;                      // the last line of the pieces before it
  std::unique_ptr<detail::ChunkPipeline> pipeline;  // last: its threads stop first

  [[noreturn]] void fail(std::int64_t line, const std::string& what) const { throwInputError(path, line, what); }

  void cutOff(std::int64_t line, const std::string& why) {
    warnings.push_back(path + ":" + std::to_string(line) + ": the last line was cut off and is ignored (" + why + ")");
  }

  // Reads the next data row into `groups`; false at the end. A last line cut
  // off by the end of the file (no newline) that does not parse is the trace
  // of an interrupted export: it is dropped with a warning.
  bool readRow() {
    std::string_view line;
    while (lines.next(line)) {
      if (detail::trim(line).empty()) continue;
      try {
        detail::parseNdiRow(line, layout, groups);
      } catch (const detail::NdiRowError& e) {
        if (!lines.lastLineTerminated()) {
          cutOff(lines.lineNumber(), e.what());
          return false;
        }
        fail(lines.lineNumber(), e.what());
      }
      row_line = lines.lineNumber();
      return true;
    }
    return false;
  }

  // Tools are the ports of the first row; two ports with the same tool name
  // are told apart by their port number.
  void learnTools() {
    for (const detail::NdiGroup& g : groups) {
      const std::string label(g.label);
      if (std::find(labels.begin(), labels.end(), label) != labels.end())
        fail(row_line, "port '" + label + "' appears twice in one row");
      std::string name = ndiPoseName(label);
      if (std::find(tools.begin(), tools.end(), name) != tools.end())
        name = name.substr(0, name.size() - 9) + portName(detail::splitPortLabel(label).port) + "ToTracker";
      labels.push_back(label);
      tools.push_back(name);
    }
  }

  void unknownPort(std::string_view port, std::int64_t line) {
    const std::string label(port);
    if (unknown.size() < kMaxUnknownPorts && std::find(unknown.begin(), unknown.end(), label) == unknown.end()) {
      unknown.push_back(label);
      warnings.push_back(path + ":" + std::to_string(line) + ": port '" + label +
                         "' was not in the first row; its poses are ignored");
    }
  }

  // The frame index and the time of a row without one: a row with no time
  // (no tools in it) keeps the previous time, so that frames stay in order.
  void finishFrame(Frame& frame, bool timed) {
    frame.index = emitted++;
    if (!timed) frame.timestamp_s = last_time;
    last_time = frame.timestamp_s;
  }

  void fill(Frame& frame) {
    frame.line = row_line;
    frame.tools.assign(labels.size(), ToolSample{});
    const bool timed = rowPoses(
        groups, layout, labels, frame.timestamp_s, [&frame](std::size_t t, const ToolSample& s) { frame.tools[t] = s; },
        [this](std::string_view label) { unknownPort(label, row_line); });
    finishFrame(frame, timed);
  }

  bool startPipeline() {
    parallel_checked = true;
    lines_done = lines.lineNumber();
    pipeline = detail::startChunkPipeline(
        lines, [this] { return std::make_unique<NdiChunk>(&layout, &labels, lines.maxLine()); });
    return pipeline != nullptr;
  }

  // The next row of the pieces, in order; a piece's error or its cut-off last
  // line comes after its rows, as readRow finds them.
  bool nextParallel(Frame& frame) {
    while (piece == nullptr || taken == piece->count) {
      if (piece != nullptr) {
        if (piece->failed) fail(lines_done + piece->error_line, piece->error);
        if (piece->cut_line > 0) {
          cutOff(lines_done + piece->cut_line, piece->cut);
          ended = true;
        }
        lines_done += piece->lines;
      }
      if (ended) return false;
      piece = static_cast<NdiChunk*>(pipeline->next(lines_done));
      taken = 0;
      if (piece == nullptr) {
        ended = true;
        return false;
      }
      if (piece->exception()) std::rethrow_exception(piece->exception());
      // Reported as the reader alone would when it reaches the rows (the line
      // in the piece's own count until then).
      for (const NdiChunk::Unknown& u : piece->unknown) unknownPort(u.label, lines_done + u.line);
    }
    const NdiChunk::Row& row = piece->rows[taken++];
    frame.line = lines_done + row.line;
    frame.tools.assign(labels.size(), ToolSample{});
    for (std::size_t k = row.first; k < row.end; ++k) frame.tools[piece->poses[k].tool] = piece->poses[k].sample;
    if (row.timed) frame.timestamp_s = row.time;
    finishFrame(frame, row.timed);
    return true;
  }
};

NdiCsvReader::NdiCsvReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.lines.open(path);
  if (m.lines.fileSize() == 0) m.fail(0, "empty file");
  std::string_view line;
  while (m.lines.next(line) && detail::trim(line).empty()) {
  }
  if (m.lines.lineNumber() == 0 || detail::trim(line).empty()) m.fail(0, "holds no header line");
  try {
    m.layout = detail::parseNdiHeader(line);
  } catch (const detail::NdiRowError& e) {
    m.fail(m.lines.lineNumber(), e.what());
  }
  m.have_row = m.readRow();
  if (m.have_row) m.learnTools();
}

NdiCsvReader::~NdiCsvReader() = default;

const std::vector<std::string>& NdiCsvReader::tools() const { return impl_->tools; }

bool NdiCsvReader::next(Frame& frame) {
  Impl& m = *impl_;
  if (m.have_row) {
    m.have_row = false;
  } else if (m.pipeline || (!m.parallel_checked && m.startPipeline())) {
    return m.nextParallel(frame);
  } else if (!m.readRow()) {
    return false;
  }
  m.fill(frame);
  return true;
}

std::vector<std::string> NdiCsvReader::warnings() const { return impl_->warnings; }

std::string NdiCsvReader::describe() const {
  const Impl& m = *impl_;
  std::string d = "NDI Track CSV export " + m.path + " (" + std::to_string(m.tools.size()) +
                  (m.tools.size() == 1 ? " tool" : " tools");
  for (std::size_t i = 0; i < m.tools.size(); ++i)
    d += std::string(i == 0 ? ": " : ", ") + m.tools[i] + " = '" + m.labels[i] + "'";
  d += m.layout.time >= 0 ? "; time = Time [sec] column, Unix epoch [s]" : "; no time column: time = NDI frame number";
  return d + ")";
}

}  // namespace pivotal::io

namespace pivotal::io {

std::vector<std::string> NdiCsvReader::toolAliases(std::size_t index) const {
  const Impl& m = *impl_;
  if (index >= m.labels.size()) return {};
  const detail::NdiPortLabel label = detail::splitPortLabel(m.labels[index]);
  std::vector<std::string> out{portName(label.port), "Port " + label.port, label.port};
  char* end = nullptr;
  const long n = std::strtol(label.port.c_str(), &end, 0);
  if (!label.port.empty() && end != nullptr && *end == '\0') out.push_back(std::to_string(n));
  return out;
}

}  // namespace pivotal::io
