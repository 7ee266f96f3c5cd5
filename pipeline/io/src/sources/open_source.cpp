#include "pivotal/io/open_source.h"

#include <filesystem>

#include "pivotal/io/error.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/matrix_reader.h"
#include "pivotal/io/ndi_csv_reader.h"
#include "pivotal/io/nrrd_reader.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/table_reader.h"
#include "text_scan.h"

namespace pivotal::io {

namespace fs = std::filesystem;

namespace {

constexpr int kSniffLines = 8;

// What the first lines of a text file look like.
struct Sniff {
  bool plus_header = false;  // first line `ObjectType = ...`
  bool ndi_header = false;   // first line `Tools,...` (NDI Track CSV export)
  bool nrrd_magic = false;   // first line `NRRD0004` (PLUS .seq.nrrd)
  int numbers = 0;           // numbers per line when all sniffed lines agree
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
    if (seen == 0 && text.compare(0, 10, "ObjectType") == 0) {
      s.plus_header = true;
      return s;
    }
    if (seen == 0 && text.compare(0, 4, "NRRD") == 0) {
      s.nrrd_magic = true;
      return s;
    }
    if (seen == 0 && text.compare(0, 6, "Tools,") == 0) {
      s.ndi_header = true;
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

void requireFile(const std::string& path, bool folder, const char* what) {
  if (folder) throwInputError(path, 0, std::string("is a folder, expected ") + what);
}

// A live OpenIGTLink client; the file-only settings do not apply.
std::unique_ptr<FrameSource> openIgtl(const SourceSpec& spec, std::string* picked) {
  IgtlOptions o;
  parseIgtlAddress(spec.path, o);
  if (!spec.format.empty() && spec.format != "auto" && spec.format != "igtl")
    throwInputError(spec.path, 0, "--format " + spec.format + " does not apply to a live igtl:// source");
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

std::unique_ptr<FrameSource> openSource(const SourceSpec& spec, std::string* picked) {
  const std::string& path = spec.path;
  if (path.empty()) throwInputError("(source)", 0, "no path given");
  if (isIgtlAddress(path)) return openIgtl(spec, picked);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throwInputError(path, 0, "no such file or folder");
  const bool folder = fs::is_directory(st);
  const std::string format = spec.format.empty() ? "auto" : detail::toLower(spec.format);
  const auto note = [&](const std::string& text) {
    if (picked != nullptr) *picked = text;
  };
  const std::string units = detail::toLower(spec.units);
  const auto noUnits = [&](const char* what) {
    if (!units.empty() && units != "mm")
      throwInputError(path, 0, std::string("units '") + spec.units + "' apply to tables only; " + what + " are in mm");
  };
  const auto plus = [&](const std::string& reason) -> std::unique_ptr<FrameSource> {
    requireFile(path, folder, "a PLUS sequence metafile");
    noUnits("PLUS sequence metafiles");
    note("PLUS sequence metafile (" + reason + ")");
    return std::make_unique<PlusSequenceReader>(path);
  };
  const auto table = [&](const std::string& reason) -> std::unique_ptr<FrameSource> {
    requireFile(path, folder, "a table file");
    if (spec.columns.empty())
      throwInputError(path, 0, "a table needs its column layout: give --columns, e.g. x,y,z,qx,qy,qz,qw");
    note("pose table with columns " + spec.columns + " (" + reason + ")");
    return std::make_unique<TableReader>(path, TableOptions{spec.columns, spec.units, spec.tool_name});
  };
  const auto matrix = [&](const std::string& reason) -> std::unique_ptr<FrameSource> {
    noUnits("4x4 matrices");
    note(std::string(folder ? "folder of 4x4 matrix files" : "4x4 matrix text") + " (" + reason + ")");
    return std::make_unique<MatrixReader>(path, spec.tool_name);
  };

  const auto nrrd = [&](const std::string& reason) -> std::unique_ptr<FrameSource> {
    requireFile(path, folder, "a PLUS .seq.nrrd file");
    noUnits("PLUS .seq.nrrd files");
    note("PLUS sequence NRRD (" + reason + ")");
    return std::make_unique<NrrdSequenceReader>(path);
  };
  const auto ndi = [&](const std::string& reason) -> std::unique_ptr<FrameSource> {
    requireFile(path, folder, "an NDI Track CSV export");
    noUnits("NDI Track CSV exports");
    note("NDI Track CSV export (" + reason + ")");
    return std::make_unique<NdiCsvReader>(path);
  };

  if (format == "plus") return plus("--format plus");
  if (format == "ndi") return ndi("--format ndi");
  if (format == "nrrd") return nrrd("--format nrrd");
  if (format == "table") return table("--format table");
  if (format == "matrix") return matrix("--format matrix");
  if (format != "auto")
    throwInputError(path, 0, "unknown format '" + spec.format + "' (auto, plus, nrrd, ndi, table or matrix)");

  if (folder) return matrix("a folder: one matrix per file");
  const std::string ext = detail::toLower(fs::path(path).extension().string());
  if (ext == ".mha" || ext == ".mhd") return plus("extension " + ext);
  if (ext == ".nrrd" || ext == ".nhdr") return nrrd("extension " + ext);
  if (fs::file_size(path, ec) == 0 && !ec) throwInputError(path, 0, "empty file");
  const Sniff s = sniff(path, !spec.columns.empty());
  if (s.plus_header) return plus("first line ObjectType = ...");
  if (s.ndi_header) return ndi("first line Tools,...");
  if (s.nrrd_magic) return nrrd("first line NRRD...");
  if (!spec.columns.empty()) return table("--columns given");
  if (s.numbers == 4) return matrix("lines of 4 numbers");
  throwInputError(path, 0,
                  "cannot tell the column layout: " + std::to_string(s.numbers) +
                      " numbers per line; give --columns, e.g. x,y,z,qx,qy,qz,qw");
}

}  // namespace pivotal::io
