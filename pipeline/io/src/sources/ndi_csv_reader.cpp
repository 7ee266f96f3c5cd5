#include "pivotal/io/ndi_csv_reader.h"

#include <algorithm>
#include <cstdlib>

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

  [[noreturn]] void fail(std::int64_t line, const std::string& what) const { throwInputError(path, line, what); }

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
          warnings.push_back(path + ":" + std::to_string(lines.lineNumber()) +
                             ": the last line was cut off and is ignored (" + e.what() + ")");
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

  std::size_t toolOf(std::string_view label, std::size_t expected) const {
    if (expected < labels.size() && labels[expected] == label) return expected;
    for (std::size_t i = 0; i < labels.size(); ++i)
      if (labels[i] == label) return i;
    return labels.size();
  }

  void fill(Frame& frame) {
    frame.tools.assign(tools.size(), ToolSample{});
    frame.index = emitted++;
    frame.line = row_line;
    bool timed = false;
    for (std::size_t k = 0; k < groups.size(); ++k) {
      const detail::NdiGroup& g = groups[k];
      // Without a time column, DESIGN.md pairs NDI poses by frame number.
      const bool has = layout.time >= 0 ? g.has_time : g.has_frame;
      if (!timed && has) {
        frame.timestamp_s = layout.time >= 0 ? g.time_s : g.frame_number;
        timed = true;
      }
      const std::size_t t = toolOf(g.label, k);
      if (t == labels.size()) {
        const std::string label(g.label);
        if (unknown.size() < kMaxUnknownPorts && std::find(unknown.begin(), unknown.end(), label) == unknown.end()) {
          unknown.push_back(label);
          warnings.push_back(path + ":" + std::to_string(row_line) + ": port '" + label +
                             "' was not in the first row; its poses are ignored");
        }
        continue;
      }
      frame.tools[t].status = g.status;
      frame.tools[t].tracker_from_tool = g.tracker_from_tool;
    }
    // A row with no time (no tools in it) keeps the previous time: frames stay in order.
    if (!timed) frame.timestamp_s = last_time;
    last_time = frame.timestamp_s;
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
