#include "pivotal/io/table_reader.h"

#include <algorithm>
#include <cmath>
#include <deque>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

constexpr int kMaxColumns = 64;

// One table line: a pose of one station.
struct Row {
  std::int64_t station = 0;
  double time = 0.0;  // from the time column, else the frame column
  bool timed = false;
  double frame_value = 0.0;       // the frame column, 0 without one
  std::optional<double> trigger;  // the trigger column, if any
  ToolSample sample;
  std::int64_t line = 0;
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

ToolSample makeSample(const TableLayout& l, const double* v, double mm_per_unit) {
  ToolSample s;
  Pose& pose = s.tracker_from_tool;
  pose.setIdentity();
  pose.translation() = Eigen::Vector3d(v[l.x], v[l.y], v[l.z]) * mm_per_unit;
  switch (l.rotation) {
    case TableLayout::Rotation::kQuaternion: {
      Eigen::Matrix3d r;
      s.status = rotationFromQuaternion(v[l.qw], v[l.qx], v[l.qy], v[l.qz], r);
      if (s.status == PoseStatus::kOk) pose.linear() = r;
      break;
    }
    case TableLayout::Rotation::kMatrix:
      for (int i = 0; i < 9; ++i) pose.matrix()(i / 3, i % 3) = v[l.r[static_cast<std::size_t>(i)]];
      s.status = sanitizePose(pose);
      break;
    case TableLayout::Rotation::kEuler: {
      const Eigen::Matrix3d r = polhemusRotation(v[l.azimuth], v[l.elevation], v[l.roll]);
      s.status = r.allFinite() ? PoseStatus::kOk : PoseStatus::kNonFinite;
      if (s.status == PoseStatus::kOk) pose.linear() = r;
      break;
    }
  }
  if (s.status == PoseStatus::kOk && !pose.translation().allFinite()) s.status = PoseStatus::kNonFinite;
  return s;
}

}  // namespace

struct TableReader::Impl {
  std::string path;
  std::string columns;
  TableLayout layout;
  double mm_per_unit = 1.0;
  LengthUnit units = LengthUnit::kMillimetre;
  detail::LineReader lines;
  std::vector<std::string> tools;
  std::vector<std::int64_t> stations;  // station number of each tool
  std::vector<std::string> warnings;
  std::vector<std::int64_t> unknown_stations;
  std::deque<Row> queue;  // rows read ahead while learning the stations
  std::int64_t emitted = 0;

  bool readRow(Row& row) {
    std::string_view line;
    double v[kMaxColumns + 1];
    while (lines.next(line)) {
      const std::string_view text = detail::trim(line);
      if (text.empty() || text.front() == '#') continue;
      const detail::NumberList n = detail::parseNumbers(text, v, kMaxColumns, true);
      const std::int64_t at = lines.lineNumber();
      // A last line without newline that does not parse was cut by an
      // interrupted recording: dropped with a warning, not an error.
      if (!lines.lastLineTerminated() && (!n.bad.empty() || n.count != layout.columns)) {
        warnings.push_back(path + ":" + std::to_string(at) + ": the last line was cut off and is ignored");
        return false;
      }
      if (!n.bad.empty())
        throwInputError(
            path, at,
            "'" + std::string(n.bad) + "' is not a number" + (at == 1 ? " (a header line? start it with #)" : ""));
      if (n.count != layout.columns)
        throwInputError(path, at,
                        "expected " + std::to_string(layout.columns) + " numbers (layout " + columns + "), found " +
                            (n.count > kMaxColumns ? "more" : std::to_string(n.count)));
      row.sample = makeSample(layout, v, mm_per_unit);
      row.line = at;
      row.timed = layout.time >= 0 || layout.frame >= 0;
      row.time = layout.time >= 0 ? v[layout.time] : layout.frame >= 0 ? v[layout.frame] : 0.0;
      row.frame_value = layout.frame >= 0 ? v[layout.frame] : 0.0;
      if (layout.trigger >= 0) row.trigger = v[layout.trigger];
      row.station = 0;
      if (layout.station >= 0) {
        const double st = v[layout.station];
        if (!(st == std::floor(st)) || std::abs(st) > 1e9)
          throwInputError(path, at, "station '" + std::to_string(st) + "' is not a whole number");
        row.station = static_cast<std::int64_t>(st);
      }
      return true;
    }
    return false;
  }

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

  // A frame is a run of lines whose stations follow frame 0's order; a
  // station at or before the previous one (or a new frame column value)
  // starts the next frame, so a station missing from a frame is kMissing.
  bool next(Frame& frame) {
    Row row;
    if (!pullRow(row)) return false;
    frame.tools.assign(tools.size(), ToolSample{});
    frame.index = emitted++;
    frame.line = row.line;
    frame.timestamp_s = row.timed ? row.time : static_cast<double>(frame.index);
    frame.trigger = row.trigger;
    const double frame_value = row.frame_value;
    std::size_t last = toolOf(row.station);
    frame.tools[last] = row.sample;
    while (pullRow(row)) {
      const std::size_t t = toolOf(row.station);
      if (t <= last || row.frame_value != frame_value) {
        queue.push_front(row);
        break;
      }
      frame.tools[t] = row.sample;
      last = t;
    }
    return true;
  }
};

TableReader::TableReader(const std::string& path, const TableOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.columns = options.columns;
  m.layout = parseTableLayout(options.columns, path);
  m.units = options.units.value_or(m.layout.default_units);
  m.mm_per_unit = millimetresPer(m.units);
  m.lines.open(path);
  if (m.lines.fileSize() == 0) throwInputError(path, 0, "empty file");
  m.learnStations(options.tool_name.empty() ? "Tool" : options.tool_name);
}

TableReader::~TableReader() = default;

const std::vector<std::string>& TableReader::tools() const { return impl_->tools; }
bool TableReader::next(Frame& frame) { return impl_->next(frame); }
std::vector<std::string> TableReader::warnings() const { return impl_->warnings; }

std::string TableReader::describe() const {
  const Impl& m = *impl_;
  std::string d = "pose table " + m.path + " (columns " + m.columns + ", positions [" + toString(m.units) + "]";
  if (m.layout.time < 0)
    d += m.layout.frame >= 0 ? "; no time column: time = frame column [s]" : "; no time column: time = frame index [s]";
  return d + ")";
}

}  // namespace pivotal::io
