#include "pivotal/io/table_reader.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>

#include "chunk_pipeline.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

constexpr int kMaxColumns = 64;
/// Lines (not blank, not comments) looked at for the first data row: a
/// preamble longer than this is not a preamble.
constexpr int kMaxPreambleLines = 200;
constexpr double kDay = 86400.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One table line: the pose of its first (or only) tool.
struct Row {
  std::int64_t station = 0;
  double time = 0.0;  // from the time columns, else the frame column
  bool timed = false;
  double frame_value = 0.0;       // the frame column, 0 without one
  std::optional<double> trigger;  // the trigger column, if any
  ToolSample sample;
  std::int64_t line = 0;
};

// A data line as far as it goes without the rows before it: its numbers,
// poses and stateless checks. What depends on earlier rows (the clock that
// must not run back, the row count, the stations' frames) is the reader's,
// in file order, so that a line parsed on a worker thread gives what the
// reader alone would.
struct ParsedRow {
  enum class Fail : std::uint8_t {
    kNone,
    kLine,     // not a data row of the layout (a cut last line: the end, with a warning)
    kClock,    // the clock columns are no clock (after the row is counted)
    kStation,  // the station is no whole number (after the clock's own check)
  };
  Row row;                   // its time waits for the clock when `clock`
  double clock_value = 0.0;  // the clock's reading (clock columns or clock text)
  bool clock = false;        // the time is `clock_value`, taken by the reader's clock
  bool of_day = false;       // that reading is a time of day (wraps at midnight)
  std::uint64_t unseen = 0;  // bit g: tool group g not seen in this row
  Fail fail = Fail::kNone;
};

// The scratch state of one line's parse (one per thread).
struct LineScratch {
  std::vector<std::string_view> fields;  // the field-by-field parse
  std::uint64_t empty = 0;               // the line's empty fields (bit per column)
  bool dated = false;                    // the time column held a date
  bool clock_text = false;               // the time column was a clock, not seconds
};

// Polhemus attitude (FORMATS.md): R = Rz(azimuth)·Ry(elevation)·Rx(roll),
// intrinsic z-y'-x'', degrees.
Eigen::Matrix3d polhemusRotation(double azimuth_deg, double elevation_deg, double roll_deg) {
  constexpr double kRad = kPi / 180.0;
  return (Eigen::AngleAxisd(azimuth_deg * kRad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(elevation_deg * kRad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_deg * kRad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

ToolSample makeSample(const TablePoseColumns& l, const double* v, double mm_per_unit) {
  ToolSample s;
  Pose& pose = s.tracker_from_tool;
  pose.setIdentity();
  pose.translation() = Eigen::Vector3d(v[l.x], v[l.y], v[l.z]) * mm_per_unit;
  switch (l.rotation) {
    case TablePoseColumns::Rotation::kQuaternion: {
      Eigen::Matrix3d r;
      s.status = rotationFromQuaternion(v[l.qw], v[l.qx], v[l.qy], v[l.qz], r);
      if (s.status == PoseStatus::kOk) pose.linear() = r;
      break;
    }
    case TablePoseColumns::Rotation::kMatrix:
      for (int i = 0; i < 9; ++i) pose.matrix()(i / 3, i % 3) = v[l.r[static_cast<std::size_t>(i)]];
      s.status = sanitizePose(pose);
      break;
    case TablePoseColumns::Rotation::kEuler: {
      const Eigen::Matrix3d r = polhemusRotation(v[l.azimuth], v[l.elevation], v[l.roll]);
      s.status = r.allFinite() ? PoseStatus::kOk : PoseStatus::kNonFinite;
      if (s.status == PoseStatus::kOk) pose.linear() = r;
      break;
    }
  }
  if (s.status == PoseStatus::kOk && !pose.translation().allFinite()) s.status = PoseStatus::kNonFinite;
  return s;
}

// Whole digits of `text` from `p`, at least `min` and at most `max` of them.
bool digits(std::string_view text, std::size_t& p, std::size_t min, std::size_t max, int& value) {
  value = 0;
  std::size_t n = 0;
  while (p < text.size() && n < max && text[p] >= '0' && text[p] <= '9') {
    value = value * 10 + (text[p++] - '0');
    ++n;
  }
  return n >= min;
}

// Days from 1970-01-01 to a proleptic Gregorian date (the usual era-based
// formula; C++17's <chrono> has no calendar).
std::int64_t daysFromCivil(std::int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const std::int64_t yoe = y - era * 400;
  const std::int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const std::int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

// A clock in text: `HH:MM:SS[.fff]` (time of day, `dated` false) or ISO-8601
// `YYYY-MM-DD[T ]HH:MM:SS[.fff][Z|±HH:MM]` (seconds since 1970, `dated`).
// Written here: no dependency parses ISO-8601 times of day with fractions.
bool parseClock(std::string_view text, double& seconds, bool& dated) {
  std::size_t p = 0;
  int year = 0, month = 0, day = 0;
  dated = text.size() >= 10 && text[4] == '-' && text[7] == '-';
  if (dated) {
    if (!digits(text, p, 4, 4, year) || text[p++] != '-' || !digits(text, p, 2, 2, month) || text[p++] != '-' ||
        !digits(text, p, 2, 2, day) || month < 1 || month > 12 || day < 1 || day > 31)
      return false;
    if (p >= text.size() || (text[p] != 'T' && text[p] != 't' && text[p] != ' ')) return false;
    ++p;
  }
  int hour = 0, minute = 0, second = 0;
  if (!digits(text, p, 1, 2, hour) || p >= text.size() || text[p++] != ':' || !digits(text, p, 2, 2, minute) ||
      p >= text.size() || text[p++] != ':' || !digits(text, p, 2, 2, second) || hour > 23 || minute > 59 || second > 60)
    return false;
  double fraction = 0.0;
  if (p < text.size() && (text[p] == '.' || text[p] == ',')) {
    ++p;
    double scale = 0.1;
    const std::size_t start = p;
    while (p < text.size() && text[p] >= '0' && text[p] <= '9') {
      fraction += (text[p++] - '0') * scale;
      scale /= 10.0;
    }
    if (p == start) return false;
  }
  double offset = 0.0;
  if (p < text.size() && (text[p] == 'Z' || text[p] == 'z')) {
    ++p;
  } else if (p < text.size() && (text[p] == '+' || text[p] == '-')) {
    const double sign = text[p++] == '-' ? -1.0 : 1.0;
    int oh = 0, om = 0;
    if (!digits(text, p, 2, 2, oh)) return false;
    if (p < text.size() && text[p] == ':') ++p;
    if (!digits(text, p, 2, 2, om)) return false;
    offset = sign * (oh * 3600.0 + om * 60.0);
  }
  if (p != text.size()) return false;
  seconds = hour * 3600.0 + minute * 60.0 + second + fraction - offset;
  if (dated) seconds += static_cast<double>(daysFromCivil(year, month, day)) * kDay;
  return true;
}

std::string clockText(double seconds_of_day) {
  const double s = std::fmod(std::max(seconds_of_day, 0.0), kDay);
  char out[32];
  std::snprintf(out, sizeof(out), "%02d:%02d:%06.3f", static_cast<int>(s / 3600),
                static_cast<int>(std::fmod(s, 3600) / 60), std::fmod(s, 60.0));
  return out;
}

std::vector<std::pair<std::string, std::string>> parseToolGroups(const std::string& tools, const std::string& path) {
  std::vector<std::pair<std::string, std::string>> groups;
  std::string_view rest = tools;
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = detail::trim(rest.substr(0, comma));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    const std::size_t eq = item.find('=');
    const std::string key(detail::trim(item.substr(0, eq)));
    const std::string name(eq == std::string_view::npos ? "" : detail::trim(item.substr(eq + 1)));
    if (key.empty() || name.empty())
      throwInputError(path, 0, "--tools '" + tools + "': give KEY=NAME pairs, e.g. a=Stylus,d=Reference");
    for (const auto& g : groups)
      if (g.first == key || g.second == name)
        throwInputError(path, 0, "--tools '" + tools + "': '" + (g.first == key ? key : name) + "' given twice");
    groups.emplace_back(key, name);
  }
  return groups;
}

// A header's fields: comma-separated when the line has a comma, else
// separated by blanks; a trailing empty field (a trailing comma) dropped.
void splitFields(std::string_view text, std::vector<std::string_view>& fields, bool drop_trailing_empty = true) {
  fields.clear();
  const bool commas = text.find(',') != std::string_view::npos;
  std::size_t p = 0;
  while (p <= text.size()) {
    if (!commas) {
      while (p < text.size() && detail::isBlank(text[p])) ++p;
      if (p == text.size()) break;
    }
    std::size_t end = p;
    while (end < text.size() && (commas ? text[end] != ',' : !detail::isBlank(text[end]))) ++end;
    fields.push_back(detail::trim(text.substr(p, end - p)));
    p = end + 1;
    if (end == text.size()) break;
  }
  if (drop_trailing_empty && commas && !fields.empty() && fields.back().empty()) fields.pop_back();
}

}  // namespace

struct TableReader::Impl {
  std::string path;
  std::string columns;  // the layout, as given or as read from the header row
  TableLayout layout;
  std::vector<char> pose_column;               // per column: belongs to a tool's pose
  std::vector<std::vector<int>> group_fields;  // per tool group: TablePoseColumns::fields()
  double mm_per_unit = 1.0;
  LengthUnit units = LengthUnit::kMillimetre;
  std::optional<double> rate_hz;
  std::optional<double> missing;  // --missing: the value of a not-seen position
  detail::LineReader lines;
  std::vector<std::string> tools;
  std::vector<std::int64_t> stations;  // station number of each tool (one-tool layouts)
  std::vector<std::string> warnings;
  std::vector<std::int64_t> unknown_stations;
  std::deque<Row> queue;  // rows read ahead while learning the stations
  Row ahead;              // next()'s row: the one read past a frame's end when has_ahead
  bool has_ahead = false;
  ParsedRow parsed;                       // the reader's own line parse
  std::vector<ToolSample> group_samples;  // the last row's pose of each tool group
  std::vector<std::int64_t> not_seen;     // per tool group: rows where the tool was not seen
  std::int64_t rows = 0;
  std::int64_t emitted = 0;
  std::string skipped_note;  // what was skipped before the first data row
  // The first data row, found while looking past a preamble.
  std::string pending;
  std::int64_t pending_line = 0;
  bool has_pending = false;
  // Clock state (clockStep).
  bool have_clock = false;
  double last_clock = 0.0;
  double day_offset = 0.0;
  std::vector<std::string_view> fields;  // header rows split into fields
  LineScratch scratch;                   // the reader's own line parse
  std::vector<ToolSample> row_samples;   // the reader's own line parse: a pose per tool group
  std::string row_error;                 // the reader's own line parse: why it failed
  // The parallel parse of a large file (detail::ChunkPipeline).
  struct Chunk;
  bool parallel_checked = false;
  bool pieces_done = false;
  Chunk* piece = nullptr;  // the piece taken, its rows from piece_row on still to take
  std::size_t piece_row = 0;
  std::int64_t piece_base = 0;                      // lines before the piece taken
  std::int64_t lines_done = 0;                      // the last line of the pieces before the one taken
  std::unique_ptr<detail::ChunkPipeline> pipeline;  // last: its threads stop first

  // The line's values into v; false with `error` set when it is not a data
  // row of the layout. Plain numbers go the fast way; empty fields and clock
  // text go field by field.
  bool parseLine(std::string_view text, double* v, std::string& error, LineScratch& s) const {
    s.empty = 0;
    s.dated = false;
    s.clock_text = false;
    const detail::NumberList n = detail::parseNumbers(text, v, kMaxColumns, true);
    if (n.bad.empty() && n.count == layout.columns) return true;
    // A trailing comma ends a row; an empty last field is a field.
    std::vector<std::string_view>& split = s.fields;
    splitFields(text, split, false);
    if (split.size() == static_cast<std::size_t>(layout.columns) + 1 && split.back().empty()) split.pop_back();
    if (split.size() != static_cast<std::size_t>(layout.columns)) {
      if (!n.bad.empty() && split.size() < static_cast<std::size_t>(layout.columns)) {
        error = "'" + std::string(n.bad) + "' is not a number";
      } else {
        error = "expected " + std::to_string(layout.columns) + " numbers (layout " + columns + "), found " +
                (split.size() > kMaxColumns ? "more" : std::to_string(split.size()));
      }
      return false;
    }
    for (std::size_t i = 0; i < split.size(); ++i) {
      const std::string_view f = split[i];
      const std::string& token = layout.tokens[i];
      if (f.empty()) {
        if (pose_column[i] == 0 && !token.empty()) {
          error = "column " + std::to_string(i + 1) + " (" + token + ") is empty";
          return false;
        }
        s.empty |= std::uint64_t{1} << i;
        v[i] = kNaN;
        continue;
      }
      if (static_cast<int>(i) == layout.time && f.find(':') != std::string_view::npos) {
        if (!parseClock(f, v[i], s.dated)) {
          error = "'" + std::string(f) + "' is not a time (HH:MM:SS.fff or YYYY-MM-DDTHH:MM:SS.fff)";
          return false;
        }
        s.clock_text = true;
        continue;
      }
      const char* end = f.data() + f.size();
      if (detail::parseDouble(f.data(), end, v[i]) != end) {
        if (token.empty()) {  // an unused column may hold anything
          v[i] = kNaN;
          continue;
        }
        error = "'" + std::string(f) + "' is not a number";
        return false;
      }
    }
    return true;
  }

  // A tool's fields say "not seen": all zero, all empty, or every position
  // field the --missing value.
  bool notSeen(std::size_t group, const double* v, std::uint64_t empty) const {
    const TablePoseColumns& p = layout.poses[group];
    const std::vector<int>& f = group_fields[group];
    const auto isEmpty = [&](int c) { return ((empty >> c) & 1U) != 0; };
    if (std::any_of(f.begin(), f.end(), isEmpty)) return true;
    if (std::all_of(f.begin(), f.end(), [&](int c) { return v[c] == 0.0; })) return true;
    if (!missing) return false;
    const auto isMissing = [&](int c) { return std::isnan(*missing) ? std::isnan(v[c]) : v[c] == *missing; };
    return isMissing(p.x) && isMissing(p.y) && isMissing(p.z);
  }

  // A row's clock reading from its clock columns or clock text; false with
  // `error` set when it is none.
  bool clockReading(const double* v, const LineScratch& s, double& t, bool& of_day, std::string& error) const {
    t = 0.0;
    of_day = false;
    if (s.clock_text) {
      t = v[layout.time];
      of_day = !s.dated;
    } else {
      bool ok = true;
      const auto part = [&](int c, double limit, const char* name, bool bounded) {
        if (c < 0 || !ok) return 0.0;
        const double x = v[c];
        if (!(x >= 0.0) || !std::isfinite(x) || (bounded && x >= limit)) {
          error = std::string(name) + " '" + std::to_string(x) + "' is not a clock value";
          ok = false;
        }
        return x;
      };
      t = part(layout.hour, 24.0, "hour", true) * 3600.0 +
          part(layout.minute, 60.0, "minute", layout.hour >= 0) * 60.0 +
          part(layout.second, 61.0, "second", layout.minute >= 0) +
          part(layout.ms, 1000.0, "ms", layout.second >= 0) * 1e-3 + part(layout.us, 1e6, "us", layout.ms >= 0) * 1e-6;
      if (!ok) return false;
      of_day = layout.hour >= 0;
    }
    if (!std::isfinite(t)) {
      error = "the time is not a finite number";
      return false;
    }
    return true;
  }

  // The time of a row from its clock reading, in file order: a time of day
  // wraps at midnight, and no clock runs back.
  double clockStep(double t, bool of_day, std::int64_t at) {
    if (of_day && have_clock && t + day_offset < last_clock - kDay / 2) day_offset += kDay;  // past midnight
    t += day_offset;
    if (have_clock && t < last_clock) {
      const std::string was = of_day ? clockText(last_clock) : std::to_string(last_clock) + " s";
      const std::string now = of_day ? clockText(t) : std::to_string(t) + " s";
      throwInputError(path, at,
                      "the clock runs backwards (" + now + " after " + was +
                          "): rows must be in time order (a jump back of more than 12 h is read as midnight)");
    }
    have_clock = true;
    last_clock = t;
    return t;
  }

  // The next data line's text, or false at the end (a cut last line is
  // dropped with a warning).
  bool nextLine(std::string_view& text, std::int64_t& at) {
    if (has_pending) {
      text = pending;
      at = pending_line;
      has_pending = false;
      return true;
    }
    std::string_view line;
    while (lines.next(line)) {
      text = detail::trim(line);
      if (text.empty() || text.front() == '#') continue;
      at = lines.lineNumber();
      return true;
    }
    return false;
  }

  // The part of a data line that needs no earlier row, into `p` (and the
  // poses of the tool groups into `samples`, one per group); `error` says
  // why it failed. Const: worker threads run it on their pieces.
  void parseRow(std::string_view text, std::int64_t at, ParsedRow& p, ToolSample* samples, LineScratch& s,
                std::string& error) const {
    double v[kMaxColumns + 1];
    p.fail = ParsedRow::Fail::kNone;
    p.clock = false;
    p.unseen = 0;
    Row& row = p.row;
    row.line = at;
    if (!parseLine(text, v, error, s)) {
      p.fail = ParsedRow::Fail::kLine;
      return;
    }
    row.timed = layout.timed() || layout.frame >= 0;
    row.frame_value = layout.frame >= 0 ? v[layout.frame] : 0.0;
    row.time = 0.0;
    if (layout.hasClockParts() || s.clock_text) {
      if (!clockReading(v, s, p.clock_value, p.of_day, error)) {
        p.fail = ParsedRow::Fail::kClock;
        return;
      }
      p.clock = true;
    } else {
      row.time = layout.time >= 0 ? v[layout.time] : row.frame_value;
    }
    row.trigger.reset();
    if (layout.trigger >= 0) row.trigger = v[layout.trigger];
    row.station = 0;
    if (layout.station >= 0) {
      const double st = v[layout.station];
      if (!(st == std::floor(st)) || std::abs(st) > 1e9) {
        error = "station '" + std::to_string(st) + "' is not a whole number";
        p.fail = ParsedRow::Fail::kStation;
        return;
      }
      row.station = static_cast<std::int64_t>(st);
    }
    for (std::size_t g = 0; g < layout.poses.size(); ++g) {
      ToolSample sample;
      if (notSeen(g, v, s.empty)) {
        p.unseen |= std::uint64_t{1} << g;
        sample.status = PoseStatus::kMissing;
      } else {
        sample = makeSample(layout.poses[g], v, mm_per_unit);
      }
      if (g == 0) row.sample = sample;
      if (layout.poses.size() > 1) samples[g] = sample;
    }
  }

  // A parsed row taken in file order: the row count, the clock, the
  // not-seen counts and the tool groups' poses; throws its error. False at
  // a cut last line (`cut`: no newline after it), which is dropped with a
  // warning.
  bool takeRow(const ParsedRow& p, const ToolSample* samples, const std::string& error, bool cut, Row& row) {
    const std::int64_t at = p.row.line;
    if (p.fail == ParsedRow::Fail::kLine) {
      // A last line without newline that does not parse was cut by an
      // interrupted recording: dropped with a warning, not an error.
      if (cut) {
        warnings.push_back(path + ":" + std::to_string(at) + ": the last line was cut off and is ignored");
        return false;
      }
      throwInputError(path, at, error);
    }
    ++rows;
    if (p.fail == ParsedRow::Fail::kClock) throwInputError(path, at, error);
    row = p.row;
    if (p.clock) row.time = clockStep(p.clock_value, p.of_day, at);
    if (p.fail == ParsedRow::Fail::kStation) throwInputError(path, at, error);
    for (std::size_t g = 0; g < layout.poses.size(); ++g) {
      if (((p.unseen >> g) & 1U) != 0) ++not_seen[g];
      if (layout.poses.size() > 1) group_samples[g] = samples[g];
    }
    return true;
  }

  bool readRow(Row& row) {
    if (!has_pending && !parallel_checked) startPipeline();
    if (parallel_checked && (pipeline || pieces_done)) return readPieceRow(row);
    std::string_view text;
    std::int64_t at = 0;
    const bool was_pending = has_pending;
    if (!nextLine(text, at)) return false;
    row_samples.resize(layout.poses.size());
    parseRow(text, at, parsed, row_samples.data(), scratch, row_error);
    return takeRow(parsed, row_samples.data(), row_error, !was_pending && !lines.lastLineTerminated(), row);
  }

  void startPipeline();
  bool readPieceRow(Row& row);

  std::size_t toolOf(std::int64_t station) const {
    return static_cast<std::size_t>(std::find(stations.begin(), stations.end(), station) - stations.begin());
  }

  // The next row of a known station; rows of a station that frame 0 did not
  // have are skipped (tools are fixed once the source is open), with a warning.
  bool pullRow(Row& row) {
    for (;;) {
      if (!queue.empty()) {
        row = queue.front();
        queue.pop_front();
      } else if (!readRow(row)) {
        return false;
      }
      if (toolOf(row.station) < stations.size()) return true;
      if (std::find(unknown_stations.begin(), unknown_stations.end(), row.station) == unknown_stations.end()) {
        unknown_stations.push_back(row.station);
        warnings.push_back(path + ":" + std::to_string(row.line) + ": station " + std::to_string(row.station) +
                           " was not in the first frame; its lines are ignored");
      }
    }
  }

  // Frame 0 runs until a station repeats; its stations are the tools.
  void learnStations(const std::string& tool_name) {
    Row row;
    while (readRow(row)) {
      queue.push_back(row);
      if (std::find(stations.begin(), stations.end(), row.station) != stations.end()) break;
      stations.push_back(row.station);
    }
    if (stations.size() <= 1) {
      tools = {tool_name + "ToTracker"};
      if (stations.empty()) stations.push_back(0);
    } else {
      for (const std::int64_t s : stations) tools.push_back("Station" + std::to_string(s) + "ToTracker");
    }
  }

  double frameTime(const Row& row, std::int64_t index) const {
    if (layout.timed()) return row.time;
    const double count = layout.frame >= 0 ? row.frame_value : static_cast<double>(index);
    return rate_hz ? count / *rate_hz : count;
  }

  // Several tool groups: one row is one frame.
  bool nextGroups(Frame& frame) {
    Row row;
    if (!readRow(row)) return false;
    frame.index = emitted++;
    frame.line = row.line;
    frame.timestamp_s = frameTime(row, frame.index);
    frame.trigger = row.trigger;
    frame.tools = group_samples;
    return true;
  }

  // A frame is a run of lines whose stations follow frame 0's order; a
  // station at or before the previous one (or a new frame column value)
  // starts the next frame, so a station missing from a frame is kMissing.
  bool next(Frame& frame) {
    if (layout.poses.size() > 1) return nextGroups(frame);
    // Rows are read into `ahead` and used from there, not copied about.
    Row& row = ahead;
    if (!has_ahead && !pullRow(row)) return false;
    has_ahead = false;
    frame.tools.assign(tools.size(), ToolSample{});
    frame.index = emitted++;
    frame.line = row.line;
    frame.timestamp_s = frameTime(row, frame.index);
    frame.trigger = row.trigger;
    const double frame_value = row.frame_value;
    std::size_t last = toolOf(row.station);
    frame.tools[last] = row.sample;
    while (pullRow(row)) {
      const std::size_t t = toolOf(row.station);
      if (t <= last || row.frame_value != frame_value) {
        has_ahead = true;  // the next frame's first row (a deque's push_front would allocate for every row)
        break;
      }
      frame.tools[t] = row.sample;
      last = t;
    }
    return true;
  }

  void setLayout(const std::string& layout_text, std::int64_t header_line) {
    columns = layout_text;
    layout = parseTableLayout(columns, path, header_line);
    pose_column.assign(static_cast<std::size_t>(layout.columns), 0);
    group_fields.clear();
    for (const TablePoseColumns& p : layout.poses) {
      group_fields.push_back(p.fields());
      for (const int c : p.fields()) pose_column[static_cast<std::size_t>(c)] = 1;
    }
    group_samples.assign(layout.poses.size(), ToolSample{});
    not_seen.assign(layout.poses.size(), 0);
  }

  // Skips --skip-lines, then finds the first data row. Lines before it are
  // skipped only when the one just before it is a header row: as many
  // fields as the layout, naming at least one declared column in its place
  // (without a layout, `groups` read it from that row's names).
  void findData(std::int64_t skip_lines, const std::vector<std::pair<std::string, std::string>>& groups,
                bool layout_given) {
    std::string_view line;
    for (std::int64_t i = 0; i < skip_lines; ++i)
      if (!lines.next(line))
        throwInputError(path, 0,
                        "--skip-lines " + std::to_string(skip_lines) + ": the file has only " +
                            std::to_string(lines.lineNumber()) + " lines");
    std::string first_bad;  // the first line that is no data row, and why
    std::int64_t first_bad_line = 0;
    std::string header;  // the last line before the data that is no data row
    std::int64_t header_line = 0;
    double v[kMaxColumns + 1];
    for (int looked = 0; looked < kMaxPreambleLines && lines.next(line);) {
      const std::string_view text = detail::trim(line);
      if (text.empty() || text.front() == '#') continue;
      ++looked;
      const std::int64_t at = lines.lineNumber();
      if (!layout_given) {
        // The header row is the first whose names give a pose.
        splitFields(text, fields);
        std::string derived;
        int poses = 0;
        for (std::size_t i = 0; i < fields.size(); ++i) {
          const std::string token = tokenOfHeaderName(std::string(fields[i]), groups);
          poses += token.find(':') != std::string::npos ? 1 : 0;
          derived += (i == 0 ? "" : ",") + (token.empty() ? std::string("_") : token);
        }
        if (poses >= 3 && fields.size() <= static_cast<std::size_t>(kMaxColumns)) {
          setLayout(derived, at);
          skipped_note = "columns from the header row (line " + std::to_string(at) + ")" +
                         (at > 1 ? ", lines 1-" + std::to_string(at) + " skipped" : "");
          return;
        }
        continue;
      }
      std::string error;
      if (parseLine(text, v, error, scratch)) {
        if (!header.empty()) checkHeader(header, header_line, first_bad, first_bad_line);
        if (at > skip_lines + 1)
          skipped_note =
              "lines " + std::to_string(skip_lines + 1) + "-" + std::to_string(at - 1) + " skipped: " +
              (header.empty() ? "blank or comments"
                              : std::to_string(header_line - skip_lines - 1) + " before the header row (line " +
                                    std::to_string(header_line) + ") and that row");
        if (skip_lines > 0)
          skipped_note = "lines 1-" + std::to_string(skip_lines) + " skipped (--skip-lines)" +
                         (skipped_note.empty() ? "" : "; " + skipped_note);
        pending = std::string(text);
        pending_line = at;
        has_pending = true;
        return;
      }
      if (first_bad.empty()) {
        first_bad = error;
        first_bad_line = at;
      }
      header = std::string(text);
      header_line = at;
    }
    if (!layout_given)
      throwInputError(path, 0,
                      "--tools reads the column names from the header row, and no line of the first " +
                          std::to_string(kMaxPreambleLines) + " names x, y and z of a tool (e.g. Xa,Ya,Za for a=" +
                          (groups.empty() ? std::string("Stylus") : groups.front().second) + "): give --columns");
    if (first_bad.empty()) return;  // no data rows at all
    if (headerMatches(header)) throwInputError(path, header_line, "a header row and no data rows after it");
    throwInputError(path, first_bad_line,
                    first_bad +
                        " (no data row follows: a preamble or header is skipped when the row just before the "
                        "data names the columns; else start those lines with # or give --skip-lines N)");
  }

  // How many of the header's fields name the declared column in their place.
  bool headerMatches(const std::string& header) {
    splitFields(header, fields);
    if (fields.size() != static_cast<std::size_t>(layout.columns)) return false;
    std::vector<std::pair<std::string, std::string>> keys;
    for (const TablePoseColumns& p : layout.poses)
      if (!p.group.empty()) keys.emplace_back(p.group, p.group);
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (layout.tokens[i].empty()) continue;
      std::string token = tokenOfHeaderName(std::string(fields[i]), keys);
      if (token.empty() && !keys.empty()) token = tokenOfHeaderName(std::string(fields[i]), {});
      const std::size_t colon = token.find(':');
      if (colon != std::string::npos) token = token.substr(colon + 1);
      if (token == layout.tokens[i]) return true;
    }
    return false;
  }

  void checkHeader(const std::string& header, std::int64_t header_line, const std::string& first_bad,
                   std::int64_t first_bad_line) {
    splitFields(header, fields);
    if (fields.size() != static_cast<std::size_t>(layout.columns))
      throwInputError(path, first_bad_line,
                      first_bad + " (lines before the data are skipped when the last of them is a header row naming " +
                          "the columns; line " + std::to_string(header_line) + " has " + std::to_string(fields.size()) +
                          " fields, the layout " + std::to_string(layout.columns) +
                          ": start the preamble with # or give --skip-lines " + std::to_string(header_line) + ")");
    if (!headerMatches(header))
      throwInputError(path, header_line,
                      "the header row '" + header + "' names none of the declared columns (layout " + columns +
                          "): check --columns, or give --skip-lines " + std::to_string(header_line));
  }
};

// A piece of a large table parsed on a worker thread: its data lines to
// ParsedRow (numbers, poses, stateless checks), up to the first that fails
// or is too long; the reader takes them in file order (Impl::takeRow). Lines
// count from 1 at the piece's first line. A parse keeps at most `cap` rows
// (about 16 384 poses: 3.5 MB), so that a piece of short rows (12 bytes
// give a row of 216) holds no more than that; the reader parses the rest of
// such a piece itself, once it has taken those rows.
struct TableReader::Impl::Chunk final : detail::TextChunk {
  static constexpr std::size_t kPoses = 16384;

  Chunk(const Impl* impl_, std::size_t max_line_)
      : impl(impl_),
        max_line(max_line_),
        groups(impl_->layout.poses.size() > 1 ? impl_->layout.poses.size() : 0),
        cap(std::max<std::size_t>(256, kPoses / (1 + groups))) {}

  const Impl* impl;  // read only: the layout and options, fixed before the pipeline started
  std::size_t max_line;
  std::size_t groups;  // poses kept per row (several tool groups), else 0
  std::size_t cap;     // rows kept by one parse
  LineScratch scratch;
  std::vector<ParsedRow> rows;      // reused; the first `count`, the last of them maybe failed
  std::vector<ToolSample> samples;  // `groups` per row
  std::size_t count = 0;
  std::int64_t lines = 0;  // the last line looked at
  std::size_t rest = 0;    // where the lines not yet parsed start (text().size(): none)
  std::string error;       // why the last row failed
  bool cut = false;        // the last row failed and is a last line cut off by the end of the file
  bool too_long = false;   // after the rows: an overlong line at too_long_line
  std::int64_t too_long_line = 0;

  void parse() override {
    lines = 0;
    cut = too_long = false;
    parseFrom(0);
  }

  // The rows from byte `from` on (lines counted on from `lines`), up to
  // `cap` of them, into rows[0, count).
  void parseFrom(std::size_t from) {
    count = 0;
    const std::string_view text = this->text();
    rest = text.size();
    detail::PieceLines in(text.substr(from));
    detail::PieceLine l;
    const std::int64_t before = lines;
    while (in.next(l)) {
      lines = before + in.count();
      if (l.raw > max_line) {
        too_long = true;
        too_long_line = lines;
        return;
      }
      const std::string_view line = detail::trim(l.line);
      if (line.empty() || line.front() == '#') continue;
      if (count == cap) {  // the reader parses on from this line
        rest = static_cast<std::size_t>(l.line.data() - text.data());
        lines -= 1;
        return;
      }
      if (count == rows.size()) {
        rows.emplace_back();
        samples.resize(rows.size() * groups);
      }
      ParsedRow& r = rows[count];
      impl->parseRow(line, lines, r, samples.data() + count * groups, scratch, error);
      ++count;
      if (r.fail != ParsedRow::Fail::kNone) {
        cut = r.fail == ParsedRow::Fail::kLine && in.atEnd() && !terminated();
        return;
      }
    }
  }
};

void TableReader::Impl::startPipeline() {
  parallel_checked = true;
  lines_done = lines.lineNumber();
  pipeline = detail::startChunkPipeline(lines, [this] { return std::make_unique<Chunk>(this, lines.maxLine()); });
}

// The next row of the pieces, in file order, as readRow reads it alone.
bool TableReader::Impl::readPieceRow(Row& row) {
  for (;;) {
    if (piece != nullptr && piece_row < piece->count) {
      const std::size_t i = piece_row++;
      ParsedRow& p = piece->rows[i];
      p.row.line += piece_base;
      return takeRow(p, piece->samples.data() + i * piece->groups, piece->error, i + 1 == piece->count && piece->cut,
                     row);
    }
    if (piece != nullptr && piece->too_long)
      throwInputError(path, piece_base + piece->too_long_line, detail::longLineMessage());
    if (piece != nullptr && piece->rest < piece->text().size()) {  // rows beyond what one parse keeps
      piece->parseFrom(piece->rest);
      piece_row = 0;
      continue;
    }
    if (!pipeline) return false;
    if (piece != nullptr) lines_done = piece_base + piece->lines;
    piece = static_cast<Chunk*>(pipeline->next(lines_done));
    piece_row = 0;
    if (piece == nullptr) {
      pipeline.reset();
      pieces_done = true;
      return false;
    }
    if (piece->exception()) std::rethrow_exception(piece->exception());
    piece_base = lines_done;
  }
}

TableReader::TableReader(const std::string& path, const TableOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  if (options.skip_lines < 0) throwInputError(path, 0, "--skip-lines must not be negative");
  if (options.rate_hz && !(*options.rate_hz > 0.0 && std::isfinite(*options.rate_hz)))
    throwInputError(path, 0, "--rate must be a positive number of frames per second");
  if (!options.missing.empty()) {
    double value = 0.0;
    const std::string text = detail::toLower(detail::trim(options.missing));
    const char* end = text.data() + text.size();
    if (detail::parseDouble(text.data(), end, value) != end)
      throwInputError(path, 0, "--missing '" + options.missing + "' is not a number (or nan)");
    m.missing = value;
  }
  m.rate_hz = options.rate_hz;
  const auto groups = parseToolGroups(options.tools, path);
  const bool layout_given = !detail::trim(options.columns).empty();
  if (!layout_given && groups.empty())
    throwInputError(path, 0, "a table needs its column layout: give --columns, e.g. x,y,z,qx,qy,qz,qw (or --tools)");
  std::string layout = options.columns;
  if (layout_given && !groups.empty()) {
    // --tools names the layout's groups: `a:x` with a=Stylus is Stylus's x.
    const TableLayout given = parseTableLayout(options.columns, path);
    for (const auto& [key, name] : groups)
      if (std::none_of(given.poses.begin(), given.poses.end(),
                       [&key = key](const TablePoseColumns& p) { return p.group == key; }))
        throwInputError(path, 0, "--tools names '" + key + "', which no column of --columns has (as " + key + ":x)");
    layout.clear();
    for (std::size_t i = 0; i < given.tokens.size(); ++i) {
      std::string group = given.groups[i];
      for (const auto& [key, name] : groups)
        if (group == key) group = name;
      layout += (i == 0 ? "" : ",") + (group.empty() ? "" : group + ":") +
                (given.tokens[i].empty() ? std::string("_") : given.tokens[i]);
    }
  }
  if (layout_given) m.setLayout(layout, 0);
  m.lines.open(path);
  if (m.lines.fileSize() == 0) throwInputError(path, 0, "empty file");
  m.findData(options.skip_lines, groups, layout_given);
  if (m.rate_hz && m.layout.timed())
    throwInputError(path, 0, "--rate applies to tables without a time column; this layout has one (" + m.columns + ")");
  m.units = options.units.value_or(m.layout.default_units);
  m.mm_per_unit = millimetresPer(m.units);
  const std::string tool_name = options.tool_name.empty() ? "Tool" : options.tool_name;
  if (m.layout.poses.size() > 1) {
    for (const TablePoseColumns& p : m.layout.poses)
      m.tools.push_back((p.group.empty() ? tool_name : p.group) + "ToTracker");
    for (std::size_t i = 0; i < m.tools.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (m.tools[i] == m.tools[j]) throwInputError(path, 0, "two tool groups are both " + m.tools[i]);
  } else {
    m.learnStations(m.layout.poses.front().group.empty() ? tool_name : m.layout.poses.front().group);
  }
}

TableReader::~TableReader() = default;

const std::vector<std::string>& TableReader::tools() const { return impl_->tools; }
bool TableReader::next(Frame& frame) { return impl_->next(frame); }

std::vector<std::string> TableReader::warnings() const {
  const Impl& m = *impl_;
  std::vector<std::string> w;
  if (!m.layout.timed() && !m.rate_hz)
    w.push_back(m.path + ": no time column and no --rate: frames are timed by their " +
                (m.layout.frame >= 0 ? "frame column" : "index") +
                " read as seconds, so speeds, dwell times and gaps are wrong; give --rate HZ or name the time "
                "columns (time, or hour,minute,second,ms)");
  for (std::size_t g = 0; g < m.not_seen.size() && g < m.layout.poses.size(); ++g)
    if (m.not_seen[g] > 0) {
      const std::string tool = m.layout.poses.size() > 1 || m.tools.size() == 1 ? m.tools[g] : "a station";
      w.push_back(m.path + ": " + tool + " not seen in " + std::to_string(m.not_seen[g]) + " of " +
                  std::to_string(m.rows) + " rows (all fields zero, empty fields" +
                  (m.missing ? ", or positions equal to --missing" : "") + "): those poses are missing");
    }
  w.insert(w.end(), m.warnings.begin(), m.warnings.end());
  return w;
}

std::string TableReader::describe() const {
  const Impl& m = *impl_;
  std::string d = "pose table " + m.path + " (columns " + m.columns + ", positions [" + toString(m.units) + "]";
  if (!m.layout.timed()) {
    const std::string count = m.layout.frame >= 0 ? "frame column" : "frame index";
    d += m.rate_hz ? "; no time column: time = " + count + " / " + std::to_string(*m.rate_hz) + " Hz"
                   : "; no time column: time = " + count + " [s]";
  } else if (m.layout.hasClockParts()) {
    d += "; time from the clock columns";
  }
  if (!m.skipped_note.empty()) d += "; " + m.skipped_note;
  return d + ")";
}

}  // namespace pivotal::io
