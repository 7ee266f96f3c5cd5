#include "pivotal/io/open_source.h"

#include <cmath>
#include <filesystem>
#include <utility>

#include "pivotal/cal/names.h"
#include "pivotal/io/error.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/input_file.h"
#include "pivotal/io/matrix_reader.h"
#include "pivotal/io/ndi_csv_reader.h"
#include "pivotal/io/nrrd_reader.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/table_reader.h"
#include "text_scan.h"

namespace pivotal::io {

namespace fs = std::filesystem;

namespace {

// What a format's opener gets: the spec, whether its path is a folder, why the
// format was chosen ("--format plus", "extension .mha"), and where the note of
// that choice goes.
struct Opening {
  const SourceSpec& spec;
  bool folder;
  std::string reason;
  std::string* picked;

  // "PLUS sequence metafile (extension .mha)"
  void note(const std::string& what) const {
    if (picked != nullptr) *picked = what + " (" + reason + ")";
  }
};

using Opener = std::unique_ptr<FrameSource> (*)(const Opening&);

// What `auto` knows of a format; each rule is tried for every format, in the
// order of the steps of detect() below and of the table.
struct Detection {
  std::vector<std::string> extensions = {};  ///< the path ends in one of these (lower case)
  const char* first_line = nullptr;          ///< the first data line starts with this
  const char* first_line_reason = nullptr;   ///< ... said as "first line ObjectType = ..."
  const char* folder_reason = nullptr;       ///< a folder is this format, said so
  int numbers_per_line = 0;                  ///< lines of this many numbers are this format
  bool by_columns = false;                   ///< --columns given: this format
};

// One recording format: a FrameSource, and this row. The order of the rows is
// the order `auto` tries them in, and the order --format lists them in.
struct FormatRow {
  SourceFormat value;
  const char* name;         ///< --format and the config's `format`
  const char* description;  ///< what it reads
  /// A folder is refused, "is a folder, expected <file_kind>"; nullptr: folders are read too.
  const char* file_kind;
  /// Positions are in mm, other --units refused ("<mm_kind> are in mm"); nullptr: --units apply.
  const char* mm_kind;
  Opener open;  ///< after those checks: notes the choice and opens the FrameSource
  Detection detect;
};

const std::vector<FormatRow>& formatTable() {
  static const std::vector<FormatRow> rows = {
      {SourceFormat::kPlus,
       "plus",
       "PLUS sequence metafile (.igs.mha, .seq.mha, .mhd)",
       "a PLUS sequence metafile",
       "PLUS sequence metafiles",
       [](const Opening& o) -> std::unique_ptr<FrameSource> {
         o.note("PLUS sequence metafile");
         return std::make_unique<PlusSequenceReader>(o.spec.path);
       },
       {{".mha", ".mhd"}, "ObjectType", "first line ObjectType = ..."}},
      {SourceFormat::kNrrd,
       "nrrd",
       "PLUS sequence NRRD (.seq.nrrd)",
       "a PLUS .seq.nrrd file",
       "PLUS .seq.nrrd files",
       [](const Opening& o) -> std::unique_ptr<FrameSource> {
         o.note("PLUS sequence NRRD");
         return std::make_unique<NrrdSequenceReader>(o.spec.path);
       },
       {{".nrrd", ".nhdr"}, "NRRD", "first line NRRD..."}},
      {SourceFormat::kNdi,
       "ndi",
       "NDI Track CSV export",
       "an NDI Track CSV export",
       "NDI Track CSV exports",
       [](const Opening& o) -> std::unique_ptr<FrameSource> {
         o.note("NDI Track CSV export");
         return std::make_unique<NdiCsvReader>(o.spec.path);
       },
       {{}, "Tools,", "first line Tools,..."}},
      {SourceFormat::kTable,
       "table",
       "pose table with a declared column layout (--columns, --units)",
       "a table file",
       nullptr,
       [](const Opening& o) -> std::unique_ptr<FrameSource> {
         if (o.spec.columns.empty() && o.spec.tools.empty())
           throwInputError(o.spec.path, 0,
                           "a table needs its column layout: give --columns, e.g. x,y,z,qx,qy,qz,qw (or --tools "
                           "with a header row)");
         o.note(o.spec.columns.empty() ? "pose table with columns from its header row (--tools " + o.spec.tools + ")"
                                       : "pose table with columns " + o.spec.columns);
         TableOptions t{o.spec.columns, o.spec.units, o.spec.tool_name};
         t.tools = o.spec.tools;
         t.skip_lines = o.spec.skip_lines;
         if (o.spec.rate_hz != 0.0) t.rate_hz = o.spec.rate_hz;
         t.missing = o.spec.missing;
         return std::make_unique<TableReader>(o.spec.path, t);
       },
       {{}, nullptr, nullptr, nullptr, 0, true}},
      {SourceFormat::kMatrix,
       "matrix",
       "4x4 matrix text, or a folder of one matrix per file",
       nullptr,
       "4x4 matrices",
       [](const Opening& o) -> std::unique_ptr<FrameSource> {
         o.note(o.folder ? "folder of 4x4 matrix files" : "4x4 matrix text");
         return std::make_unique<MatrixReader>(o.spec.path, o.spec.tool_name);
       },
       {{}, nullptr, nullptr, "a folder: one matrix per file", 4, false}},
  };
  return rows;
}

// What no reader hands on, whatever the format: a time that is not a finite
// number is bad input (file and line); a coordinate beyond 1 km is no
// tracker's measurement (a pose of 1e300 mm would reach every figure as
// inf or null), so that pose is NaN-like, counted and warned about; time
// that runs backwards, or never moves, is warned about, since speeds, dwell
// times and pairing gaps are computed from it.
class CheckedSource final : public FrameSource {
 public:
  static constexpr double kMaxCoordinateMm = 1e6;

  CheckedSource(std::unique_ptr<FrameSource> inner, std::string path)
      : inner_(std::move(inner)), path_(std::move(path)) {}

  [[nodiscard]] const std::vector<std::string>& tools() const override { return inner_->tools(); }
  [[nodiscard]] std::string describe() const override { return inner_->describe(); }
  [[nodiscard]] std::vector<std::string> toolAliases(std::size_t index) const override {
    return inner_->toolAliases(index);
  }
  [[nodiscard]] std::optional<std::int64_t> declaredFrames() const override { return inner_->declaredFrames(); }

  bool next(Frame& frame) override {
    if (!inner_->next(frame)) return false;
    const double t = frame.timestamp_s;
    if (!std::isfinite(t))
      throwInputError(path_, frame.line,
                      "frame " + std::to_string(frame.index) + ": time " + (std::isnan(t) ? "NaN" : "Inf") +
                          " is not a number of seconds");
    for (ToolSample& s : frame.tools)
      if (s.status == PoseStatus::kOk &&
          !(s.tracker_from_tool.translation().cwiseAbs().maxCoeff() <= kMaxCoordinateMm)) {
        s.status = PoseStatus::kNonFinite;
        if (non_physical_++ == 0) first_non_physical_line_ = frame.line;
      }
    if (frames_ > 0 && t < last_) {
      if (backwards_++ == 0) {
        first_back_line_ = frame.line;
        first_back_ = {last_, t};
      }
    }
    if (frames_ == 0) first_ = t;
    moved_ = moved_ || t != first_;
    last_ = t;
    ++frames_;
    return true;
  }

  [[nodiscard]] std::vector<std::string> warnings() const override {
    std::vector<std::string> w = inner_->warnings();
    const auto at = [&](std::int64_t line) { return path_ + (line > 0 ? ":" + std::to_string(line) : "") + ": "; };
    if (non_physical_ > 0)
      w.push_back(at(first_non_physical_line_) + std::to_string(non_physical_) +
                  " poses with a coordinate beyond 1 km (not a measurement): not used");
    if (backwards_ > 0)
      w.push_back(at(first_back_line_) + "time runs backwards " + std::to_string(backwards_) + " time" +
                  (backwards_ == 1 ? "" : "s") + " (first " + std::to_string(first_back_.second) + " s after " +
                  std::to_string(first_back_.first) + " s): speeds, dwell times and pairing use these times");
    if (frames_ > 1 && !moved_)
      w.push_back(path_ + ": every frame has the same time (" + std::to_string(first_) +
                  " s): speeds and dwell times cannot be measured");
    return w;
  }

 private:
  std::unique_ptr<FrameSource> inner_;
  std::string path_;
  std::int64_t frames_ = 0;
  double first_ = 0.0;
  double last_ = 0.0;
  bool moved_ = false;
  std::int64_t backwards_ = 0;
  std::int64_t first_back_line_ = 0;
  std::pair<double, double> first_back_{0.0, 0.0};
  std::int64_t non_physical_ = 0;
  std::int64_t first_non_physical_line_ = 0;
};

// Opens `row`'s format: its refusals first (a folder, --units), then its opener.
std::unique_ptr<FrameSource> openAs(const FormatRow& row, const Opening& o) {
  if (row.file_kind != nullptr && o.folder)
    throwInputError(o.spec.path, 0, std::string("is a folder, expected ") + row.file_kind);
  if (row.value != SourceFormat::kTable) {
    const SourceSpec& t = o.spec;
    const char* option = !t.tools.empty()     ? "--tools"
                         : t.skip_lines != 0  ? "--skip-lines"
                         : t.rate_hz != 0.0   ? "--rate"
                         : !t.missing.empty() ? "--missing"
                                              : nullptr;
    if (option != nullptr)
      throwInputError(o.spec.path, 0,
                      std::string(option) + " applies to pose tables only; this is read as " + row.description);
  }
  if (row.mm_kind != nullptr && o.spec.units && *o.spec.units != LengthUnit::kMillimetre)
    throwInputError(
        o.spec.path, 0,
        std::string("units '") + toString(*o.spec.units) + "' apply to tables only; " + row.mm_kind + " are in mm");
  return std::make_unique<CheckedSource>(row.open(o), o.spec.path);
}

constexpr int kSniffLines = 8;

// What the first lines of a text file look like: the row whose first-line
// mark they carry, else how many numbers each line holds.
struct Sniff {
  const FormatRow* marked = nullptr;
  int numbers = 0;  // numbers per line when all sniffed lines agree
};

// With a layout given (`layout_given`), lines that do not fit are left for
// the table reader, whose message names the line and the layout.
Sniff sniff(const std::string& path, bool layout_given) {
  detail::LineReader lines(std::size_t{64} << 10);
  lines.open(path);
  Sniff s;
  std::string_view line;
  int seen = 0;
  std::int64_t first_line = 0;
  double v[65];
  while (seen < kSniffLines && lines.next(line)) {
    const std::string_view text = detail::trim(line);
    if (text.empty() || text.front() == '#') continue;
    if (seen == 0)
      for (const FormatRow& row : formatTable())
        if (row.detect.first_line != nullptr && text.rfind(row.detect.first_line, 0) == 0) {
          s.marked = &row;
          return s;
        }
    const detail::NumberList n = detail::parseNumbers(text, v, 64, true);
    if (layout_given && (!n.bad.empty() || (seen > 0 && n.count != s.numbers))) return s;
    if (!n.bad.empty())
      throwInputError(path, lines.lineNumber(),
                      "cannot tell the format: '" + std::string(n.bad) + "' is not a number (give --format)");
    if (seen == 0) {
      s.numbers = n.count;
      first_line = lines.lineNumber();
    } else if (n.count != s.numbers) {
      throwInputError(path, lines.lineNumber(),
                      "cannot tell the format: " + std::to_string(n.count) + " numbers here, " +
                          std::to_string(s.numbers) + " at line " + std::to_string(first_line));
    }
    ++seen;
  }
  if (seen == 0) throwInputError(path, 0, "holds no data lines");
  return s;
}

const FormatRow& rowOf(SourceFormat format) {
  for (const FormatRow& row : formatTable())
    if (row.value == format) return row;
  throw std::invalid_argument("no such recording format");
}

// `auto`: a folder, then the extension, then the first lines (a mark, or
// --columns, or a count of numbers per line), each rule over every format.
std::unique_ptr<FrameSource> detect(const SourceSpec& spec, bool folder, std::string* picked) {
  const std::string& path = spec.path;
  const auto open = [&](const FormatRow& row, const std::string& reason) {
    return openAs(row, Opening{spec, folder, reason, picked});
  };
  if (folder)
    for (const FormatRow& row : formatTable())
      if (row.detect.folder_reason != nullptr) return open(row, row.detect.folder_reason);
  const std::string ext = detail::toLower(fs::path(path).extension().string());
  for (const FormatRow& row : formatTable())
    for (const std::string& e : row.detect.extensions)
      if (ext == e) return open(row, "extension " + ext);
  std::error_code ec;
  if (fs::file_size(path, ec) == 0 && !ec) throwInputError(path, 0, "empty file");
  const bool table_options = !spec.columns.empty() || !spec.tools.empty();
  const Sniff s = sniff(path, table_options || spec.skip_lines > 0);
  if (s.marked != nullptr && spec.skip_lines == 0) return open(*s.marked, s.marked->detect.first_line_reason);
  if (table_options)
    for (const FormatRow& row : formatTable())
      if (row.detect.by_columns) return open(row, spec.columns.empty() ? "--tools given" : "--columns given");
  for (const FormatRow& row : formatTable())
    if (row.detect.numbers_per_line > 0 && row.detect.numbers_per_line == s.numbers)
      return open(row, "lines of " + std::to_string(s.numbers) + " numbers");
  throwInputError(path, 0,
                  "cannot tell the column layout: " + std::to_string(s.numbers) +
                      " numbers per line; give --columns, e.g. x,y,z,qx,qy,qz,qw");
}

// A live OpenIGTLink client; the file-only settings do not apply.
std::unique_ptr<FrameSource> openIgtl(const SourceSpec& spec, std::string* picked) {
  IgtlOptions o;
  parseIgtlAddress(spec.path, o);
  if (spec.format != SourceFormat::kAuto)
    throwInputError(spec.path, 0,
                    std::string("--format ") + toString(spec.format) + " does not apply to a live igtl:// source");
  o.tools = spec.live_tools;
  o.max_skew_ms = spec.max_skew_ms;
  o.max_frames = spec.max_frames;
  o.duration_s = spec.duration_s;
  o.idle_timeout_s = spec.idle_timeout_s;
  o.connect_timeout_s = spec.connect_timeout_s;
  o.reconnect_timeout_s = spec.reconnect_timeout_s;
  o.stop = spec.stop;
  o.on_wait = spec.on_wait;
  if (picked != nullptr) *picked = "live OpenIGTLink client (igtl:// address)";
  return std::make_unique<IgtlSource>(o);
}

}  // namespace

const std::vector<SourceFormatName>& sourceFormats() {
  static const std::vector<SourceFormatName> names = [] {
    std::vector<SourceFormatName> n{
        {SourceFormat::kAuto, "auto", "tell by the path: a folder, the extension, the first lines"}};
    for (const FormatRow& row : formatTable()) n.push_back({row.value, row.name, row.description});
    return n;
  }();
  return names;
}

std::vector<std::string> sourceFormatNames() { return cal::namesIn(sourceFormats()); }

const char* toString(SourceFormat format) { return cal::nameIn(sourceFormats(), format); }

std::optional<SourceFormat> findSourceFormat(std::string_view name) { return cal::valueIn(sourceFormats(), name); }

SourceFormat parseSourceFormat(const std::string& name, const std::string& where) {
  const std::string lower = detail::toLower(name);
  if (lower.empty() || (lower == "igtl" && isIgtlAddress(where))) return SourceFormat::kAuto;
  if (const auto format = findSourceFormat(lower)) return *format;
  throwInputError(where, 0,
                  "unknown format '" + name + "' (" + cal::joinNames(sourceFormatNames(), ", ", " or ") + ")");
}

bool readsFolders(SourceFormat format) {
  return format == SourceFormat::kAuto || rowOf(format).detect.folder_reason != nullptr;
}

std::unique_ptr<FrameSource> openSource(const SourceSpec& spec, std::string* picked) {
  const std::string& path = spec.path;
  if (path.empty()) throwInputError("(source)", 0, "no path given");
  if (isIgtlAddress(path)) return openIgtl(spec, picked);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) {
    // A link that loops, or leads nowhere, is said as such.
    if (fs::is_symlink(fs::symlink_status(path, ec))) requireRegularFile(path, "a recording");
    throwInputError(path, 0, "no such file or folder");
  }
  const bool folder = fs::is_directory(st);
  if (spec.format == SourceFormat::kAuto) return detect(spec, folder, picked);
  return openAs(rowOf(spec.format), Opening{spec, folder, std::string("--format ") + toString(spec.format), picked});
}

}  // namespace pivotal::io
