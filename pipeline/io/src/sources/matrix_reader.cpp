#include "pivotal/io/matrix_reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>

#include "chunk_pipeline.h"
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

// The numbers of one row of a 4x4 (`text`: neither blank nor a comment);
// false with what is wrong with it.
bool parseRow(std::string_view text, double (&v)[5], std::string& error) {
  const detail::NumberList n = detail::parseNumbers(text, v, 4, true);
  if (!n.bad.empty()) {
    error = "'" + std::string(n.bad) + "' is not a number";
  } else if (n.count != 4) {
    error = "expected 4 numbers (a row of a 4x4 matrix), found " +
            (n.count > 4 ? std::string("more") : std::to_string(n.count));
  }
  return n.bad.empty() && n.count == 4;
}

// The rows of the 4x4 in progress.
struct MatrixRows {
  int rows = 0;
  std::int64_t first_line = 0;

  // Adds a row to `pose`; true once its 4x4 is complete. Its last row must
  // be 0 0 0 1: else `error` says so.
  bool add(Pose& pose, const double* v, std::int64_t line, std::string_view text, std::string& error) {
    if (rows == 0) first_line = line;
    for (int c = 0; c < 4; ++c) pose.matrix()(rows, c) = v[c];
    if (++rows < 4) return false;
    rows = 0;
    if (!isLastRow(v)) error = "last row of a 4x4 pose must be 0 0 0 1, found '" + std::string(text) + "'";
    return true;
  }

  static bool isLastRow(const double* v) {
    const double off = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]) + std::abs(v[3] - 1.0);
    return off <= 1e-6;
  }
};

// Reads the next 4x4 matrix: false at a clean end of file.
bool readMatrix(detail::LineReader& lines, Pose& pose, std::int64_t& first_line) {
  MatrixRows m;
  std::string_view line;
  std::string error;
  double v[5];
  while (lines.next(line)) {
    const std::string_view text = detail::trim(line);
    if (text.empty() || text.front() == '#') continue;
    if (!parseRow(text, v, error)) throwInputError(lines.path(), lines.lineNumber(), error);
    if (!m.add(pose, v, lines.lineNumber(), text, error)) continue;
    if (!error.empty()) throwInputError(lines.path(), lines.lineNumber(), error);
    first_line = m.first_line;
    return true;
  }
  if (m.rows > 0)
    throwInputError(lines.path(), lines.lineNumber(),
                    "file ends inside a 4x4 matrix (" + std::to_string(m.rows) + " of its 4 rows)");
  return false;
}

// A row of a piece, parsed.
struct Row {
  double v[5];
  std::int64_t line = 0;  // in the piece
  std::string_view text;  // into the piece
};

// A piece of a large matrix file parsed on a worker thread. Which row of a
// 4x4 a piece starts with depends on every row before it, so the worker
// parses all rows (the numbers: most of the time), then guesses: the row
// after the first that reads 0 0 0 1 starts a 4x4 (the body), and it
// groups the body's rows into poses from there. The reader checks the
// guess, taking the rows before (the head) into the 4x4 in progress: when
// that 4x4 is then complete, the guess was right and the body's poses are
// used; else it groups the rows itself. Lines count from 1 at the piece's
// first line.
struct MatrixChunk final : detail::TextChunk {
  explicit MatrixChunk(std::size_t max_line_) : max_line(max_line_) {}

  std::size_t max_line;
  std::vector<Row> rows;  // reused; up to a row that does not parse
  std::size_t count = 0;
  std::size_t body = 0;      // first row of the body (count: none)
  std::size_t leftover = 0;  // first row of an incomplete 4x4 at the end of the body
  std::vector<Frame> frames;
  std::size_t frame_count = 0;
  std::int64_t lines = 0;
  bool row_failed = false;  // after the rows, at row_line
  std::int64_t row_line = 0;
  std::string row_error;
  bool body_failed = false;  // after the body's poses, at body_line
  std::int64_t body_line = 0;
  std::string body_error;

  void parse() override {
    count = frame_count = 0;
    lines = 0;
    row_failed = body_failed = false;
    parseRows();
    groupBody();
  }

  void parseRows() {
    const std::string_view text = this->text();
    const char* p = text.data();
    const char* const end = p + text.size();
    std::string error;
    while (p < end) {
      const detail::PieceLine l = detail::pieceLine(p, end);
      ++lines;
      const bool too_long = l.raw > max_line;
      const std::string_view line = detail::trim(l.line);
      p = l.next;
      if (too_long) error = detail::longLineMessage();
      if (!too_long && (line.empty() || line.front() == '#')) continue;
      if (count == rows.size()) rows.emplace_back();
      Row& r = rows[count];
      if (too_long || !parseRow(line, r.v, error)) {
        row_failed = true;
        row_line = lines;
        row_error = error;
        return;
      }
      r.line = lines;
      r.text = line;
      ++count;
    }
  }

  void groupBody() {
    body = count;
    for (std::size_t i = 0; i < count; ++i) {
      if (MatrixRows::isLastRow(rows[i].v)) {
        body = i + 1;
        break;
      }
    }
    MatrixRows m;
    std::string error;
    leftover = body;
    for (std::size_t i = body; i < count; ++i) {
      if (frame_count == frames.size()) frames.emplace_back();
      Frame& f = frames[frame_count];
      if (m.rows == 0) f.tools.assign(1, ToolSample{});
      Pose& pose = f.tools[0].tracker_from_tool;
      if (!m.add(pose, rows[i].v, rows[i].line, rows[i].text, error)) continue;
      if (!error.empty()) {
        body_failed = true;
        body_line = rows[i].line;
        body_error = error;
        return;
      }
      f.tools[0].status = sanitizePose(pose);
      f.line = m.first_line;
      ++frame_count;
      leftover = i + 1;
    }
  }
};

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

  // The parallel parse of a large file (detail::ChunkPipeline).
  bool parallel_checked = false;
  bool parallel = false;
  MatrixRows partial;  // the 4x4 in progress across pieces, in `partial_pose`
  Pose partial_pose = Pose::Identity();
  std::vector<Frame> ready;  // poses of the piece taken, to hand out: the first ready_count
  std::size_t ready_count = 0, ready_taken = 0;
  bool failed = false;  // once `ready` is handed out: failure_line, failure
  std::int64_t failure_line = 0;
  std::string failure;
  std::int64_t lines_done = 0;                      // the last line of the pieces taken so far
  std::unique_ptr<detail::ChunkPipeline> pipeline;  // last: its threads stop first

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

  bool startPipeline() {
    parallel_checked = true;
    if (folder) return false;
    lines_done = lines.lineNumber();
    pipeline = detail::startChunkPipeline(lines, [this] { return std::make_unique<MatrixChunk>(lines.maxLine()); });
    parallel = pipeline != nullptr;
    return parallel;
  }

  // A row of a piece (lines counted after `base`) into the 4x4 in progress,
  // as readMatrix takes it; false when it failed (the failure waits until
  // the poses before it are handed out).
  bool addRow(const Row& r, std::int64_t base) {
    std::string error;
    if (!partial.add(partial_pose, r.v, base + r.line, r.text, error)) return true;
    if (!error.empty()) return deferFailure(base + r.line, error);
    Frame& f = nextReady();
    f.tools.assign(1, ToolSample{});
    f.tools[0].tracker_from_tool = partial_pose;
    f.tools[0].status = sanitizePose(f.tools[0].tracker_from_tool);
    f.line = partial.first_line;
    return true;
  }

  bool deferFailure(std::int64_t line, const std::string& what) {
    failed = true;
    failure_line = line;
    failure = what;
    return false;
  }

  // The next slot of `ready`: frames are swapped, never freed, so that their
  // storage goes round between the pieces, the reader and its caller.
  Frame& nextReady() {
    if (ready_count == ready.size()) ready.emplace_back();
    return ready[ready_count++];
  }

  // The poses of the next piece, in file order, into `ready`.
  void takePiece() {
    ready_count = ready_taken = 0;
    auto* c = static_cast<MatrixChunk*>(pipeline->next(lines_done));
    if (c == nullptr) {
      if (partial.rows > 0)
        deferFailure(lines_done, "file ends inside a 4x4 matrix (" + std::to_string(partial.rows) + " of its 4 rows)");
      pipeline.reset();
      return;
    }
    if (c->exception()) std::rethrow_exception(c->exception());
    const std::int64_t base = lines_done;
    lines_done += c->lines;
    const std::size_t head = std::min(c->body, c->count);
    for (std::size_t i = 0; i < head; ++i)
      if (!addRow(c->rows[i], base)) return;
    if (partial.rows == 0 && c->body < c->count) {  // the guess was right
      for (std::size_t i = 0; i < c->frame_count; ++i) {
        Frame& f = nextReady();
        std::swap(f, c->frames[i]);
        f.line += base;
      }
      if (c->body_failed) {
        deferFailure(base + c->body_line, c->body_error);
        return;
      }
      for (std::size_t i = c->leftover; i < c->count; ++i) addRow(c->rows[i], base);  // fewer than 4
    } else {
      for (std::size_t i = head; i < c->count; ++i)
        if (!addRow(c->rows[i], base)) return;
    }
    if (c->row_failed) deferFailure(base + c->row_line, c->row_error);
  }

  bool nextParallel(Frame& frame) {
    while (ready_taken == ready_count) {
      if (failed) throwInputError(path, failure_line, failure);
      if (!pipeline) return false;
      takePiece();
    }
    std::swap(frame, ready[ready_taken++]);
    frame.timestamp_s = static_cast<double>(emitted);
    frame.index = emitted++;
    return true;
  }

  bool next(Frame& frame) {
    if (parallel || (!parallel_checked && startPipeline())) return nextParallel(frame);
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
