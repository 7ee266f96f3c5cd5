#include "pivotal/io/matrix_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

namespace fs = std::filesystem;

namespace {

bool allDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Nanoseconds in a file name to seconds, split so that epoch times (19 digits)
// keep their sub-microsecond part in the double.
double secondsFromNanoseconds(const std::string& digits) {
  const std::size_t n = digits.size();
  const std::string whole = n > 9 ? digits.substr(0, n - 9) : "0";
  const std::string frac = n > 9 ? digits.substr(n - 9) : digits;
  return std::stod(whole) + std::stod(frac) * 1e-9;
}

// Reads the next 4x4 matrix: false at a clean end of file.
bool readMatrix(detail::LineReader& lines, Pose& pose, std::int64_t& first_line) {
  int rows = 0;
  std::string_view line;
  double v[5];
  while (lines.next(line)) {
    const std::string_view text = detail::trim(line);
    if (text.empty() || text.front() == '#') continue;
    const detail::NumberList n = detail::parseNumbers(text, v, 4, true);
    if (!n.bad.empty())
      throwInputError(lines.path(), lines.lineNumber(), "'" + std::string(n.bad) + "' is not a number");
    if (n.count != 4)
      throwInputError(lines.path(), lines.lineNumber(),
                      "expected 4 numbers (a row of a 4x4 matrix), found " +
                          (n.count > 4 ? std::string("more") : std::to_string(n.count)));
    if (rows == 0) first_line = lines.lineNumber();
    for (int c = 0; c < 4; ++c) pose.matrix()(rows, c) = v[c];
    if (++rows < 4) continue;
    const double off = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]) + std::abs(v[3] - 1.0);
    if (!(off <= 1e-6))
      throwInputError(lines.path(), lines.lineNumber(),
                      "last row of a 4x4 pose must be 0 0 0 1, found '" + std::string(text) + "'");
    return true;
  }
  if (rows > 0)
    throwInputError(lines.path(), lines.lineNumber(),
                    "file ends inside a 4x4 matrix (" + std::to_string(rows) + " of its 4 rows)");
  return false;
}

}  // namespace

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = a[i] >= '0' && a[i] <= '9', db = b[j] >= '0' && b[j] <= '9';
    if (da && db) {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && a[ei] >= '0' && a[ei] <= '9') ++ei;
      while (ej < b.size() && b[ej] >= '0' && b[ej] <= '9') ++ej;
      std::size_t si = i, sj = j;  // skip leading zeros, then compare by length and digits
      while (si + 1 < ei && a[si] == '0') ++si;
      while (sj + 1 < ej && b[sj] == '0') ++sj;
      if (ei - si != ej - sj) return ei - si < ej - sj;
      const int c = a.compare(si, ei - si, b, sj, ej - sj);
      if (c != 0) return c < 0;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return a.size() - i < b.size() - j;
  return a < b;
}

struct MatrixReader::Impl {
  std::string path;
  std::vector<std::string> tools;
  detail::LineReader lines;
  bool folder = false;
  std::vector<fs::path> files;  // folder: its files in natural order
  bool named_by_time = false;   // folder: every name is a nanosecond timestamp
  std::size_t next_file = 0;
  std::int64_t emitted = 0;

  void listFolder() {
    for (const fs::directory_entry& e : fs::directory_iterator(path)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && !name.empty() && name[0] != '.') files.push_back(e.path());
    }
    if (files.empty()) throwInputError(path, 0, "folder holds no matrix files");
    std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
      return naturalLess(a.filename().string(), b.filename().string());
    });
    named_by_time = std::all_of(files.begin(), files.end(), [](const fs::path& p) {
      const std::string stem = p.stem().string();
      return allDigits(stem) && stem.size() >= 16 && stem.size() <= 19;
    });
  }

  bool next(Frame& frame) {
    frame.tools.assign(1, ToolSample{});
    Pose& pose = frame.tools[0].tracker_from_tool;
    if (folder) {
      if (next_file == files.size()) return false;
      const fs::path& file = files[next_file++];
      lines.open(file.string());
      if (!readMatrix(lines, pose, frame.line)) throwInputError(file.string(), 0, "holds no 4x4 matrix");
      Pose extra;
      std::int64_t extra_line = 0;
      if (readMatrix(lines, extra, extra_line))
        throwInputError(file.string(), extra_line, "a second matrix: a folder holds one 4x4 matrix per file");
      frame.line = 0;  // the line is that of another file than the source's path
      frame.timestamp_s = named_by_time ? secondsFromNanoseconds(file.stem().string()) : static_cast<double>(emitted);
    } else {
      if (!readMatrix(lines, pose, frame.line)) return false;
      frame.timestamp_s = static_cast<double>(emitted);
    }
    frame.tools[0].status = sanitizePose(pose);
    frame.index = emitted++;
    return true;
  }
};

MatrixReader::MatrixReader(const std::string& path, const std::string& tool_name) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.tools = {(tool_name.empty() ? std::string("Tool") : tool_name) + "ToTracker"};
  std::error_code ec;
  m.folder = fs::is_directory(path, ec);
  if (m.folder) {
    m.listFolder();
  } else {
    m.lines.open(path);
    if (m.lines.fileSize() == 0) throwInputError(path, 0, "empty file");
  }
}

MatrixReader::~MatrixReader() = default;

const std::vector<std::string>& MatrixReader::tools() const { return impl_->tools; }
bool MatrixReader::next(Frame& frame) { return impl_->next(frame); }

std::string MatrixReader::describe() const {
  const Impl& m = *impl_;
  if (!m.folder) return "4x4 matrix file " + m.path + " (time = frame index [s])";
  return "folder of 4x4 matrix files " + m.path + " (" + std::to_string(m.files.size()) + " files, " +
         (m.named_by_time ? "time from the file names [ns]" : "time = frame index [s]") + ")";
}

}  // namespace pivotal::io
