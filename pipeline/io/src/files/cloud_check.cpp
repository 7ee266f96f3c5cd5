#include "cloud_check.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivotal/io/error.h"

namespace pivotal::io::detail {

namespace {

// Headers are short; a file whose header does not end within this many bytes
// is not a cloud (and is never read whole to find out).
constexpr std::size_t kMaxHeader = std::size_t{1} << 16;
// Counts beyond this are refused before any multiplication can overflow.
constexpr std::uint64_t kMaxCount = std::uint64_t{1} << 40;

struct Prefix {
  std::string bytes;       // the first kMaxHeader bytes (or fewer)
  std::uint64_t size = 0;  // the whole file's size
};

Prefix readPrefix(const std::string& path, const std::string& open_as) {
  const std::string& file = open_as.empty() ? path : open_as;
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throwInputError(path, 0, "is a directory, expected a cloud file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throwInputError(path, 0, "cannot open: " + std::string(std::strerror(errno)));
  Prefix p;
  p.size = std::filesystem::file_size(file, ec);
  if (ec) throwInputError(path, 0, "cannot read its size");
  if (p.size == 0) throwInputError(path, 0, "file is empty");
  p.bytes.resize(static_cast<std::size_t>(std::min<std::uint64_t>(p.size, kMaxHeader)));
  in.read(p.bytes.data(), static_cast<std::streamsize>(p.bytes.size()));
  p.bytes.resize(static_cast<std::size_t>(in.gcount()));
  return p;
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream s(line);
  std::vector<std::string> w;
  for (std::string t; s >> t;) w.push_back(t);
  return w;
}

std::uint64_t parseCount(const std::string& path, std::int64_t line, const std::string& text, const char* what) {
  std::uint64_t v = 0;
  if (text.empty() || text.size() > 15 || !std::all_of(text.begin(), text.end(), ::isdigit))
    throwInputError(path, line, std::string("bad ") + what + " '" + text + "'");
  v = std::stoull(text);
  if (v > kMaxCount) throwInputError(path, line, std::string(what) + " " + text + " is beyond any real cloud");
  return v;
}

// Splits the header into lines up to (and including) the line for which
// `last` returns true; `end` receives the offset of the first data byte.
template <class Last>
std::vector<std::string> headerLines(const std::string& path, const Prefix& p, Last last, std::size_t& end) {
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < p.bytes.size()) {
    const std::size_t nl = p.bytes.find('\n', pos);
    if (nl == std::string::npos) break;
    std::string line = p.bytes.substr(pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos)
      throwInputError(path, static_cast<std::int64_t>(lines.size() + 1), "binary bytes in the header");
    lines.push_back(line);
    pos = nl + 1;
    if (last(line)) {
      end = pos;
      return lines;
    }
  }
  throwInputError(path, 0, "header does not end (truncated file, or not this format)");
}

bool has(const std::vector<std::string>& v, const char* name) { return std::find(v.begin(), v.end(), name) != v.end(); }

}  // namespace

std::size_t plyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

CloudHeader checkPcdFile(const std::string& path, const std::string& open_as) {
  const Prefix p = readPrefix(path, open_as);
  std::size_t end = 0;
  const auto lines = headerLines(
      path, p, [](const std::string& l) { return l.rfind("DATA", 0) == 0; }, end);
  CloudHeader h;
  std::vector<std::string> sizes, types, counts;
  std::uint64_t width = 0, height = 1;
  bool have_points = false, have_width = false;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto line_no = static_cast<std::int64_t>(i + 1);
    const std::string& line = lines[i];
    if (line.empty()) continue;
    if (line[0] == '#') {
      h.comments.push_back(line.size() > 2 && line[1] == ' ' ? line.substr(2) : line.substr(1));
      continue;
    }
    auto w = words(line);
    const std::string key = w.front();
    w.erase(w.begin());
    if (key == "VERSION") continue;
    if (key == "FIELDS")
      h.fields = w;
    else if (key == "SIZE")
      sizes = w;
    else if (key == "TYPE")
      types = w;
    else if (key == "COUNT")
      counts = w;
    else if (key == "WIDTH" && w.size() == 1) {
      width = parseCount(path, line_no, w[0], "WIDTH");
      have_width = true;
    } else if (key == "HEIGHT" && w.size() == 1)
      height = parseCount(path, line_no, w[0], "HEIGHT");
    else if (key == "VIEWPOINT" && w.size() == 7)
      continue;
    else if (key == "POINTS" && w.size() == 1) {
      h.points = parseCount(path, line_no, w[0], "POINTS");
      have_points = true;
    } else if (key == "DATA" && w.size() == 1)
      h.format = w[0];
    else
      throwInputError(path, line_no, "not a PCD header line: '" + line.substr(0, 60) + "'");
  }
  const auto data_line = static_cast<std::int64_t>(lines.size());
  if (h.fields.empty()) throwInputError(path, 0, "PCD header has no FIELDS");
  if (counts.empty()) counts.assign(h.fields.size(), "1");
  if (sizes.size() != h.fields.size() || types.size() != h.fields.size() || counts.size() != h.fields.size())
    throwInputError(path, 0, "PCD header: FIELDS, SIZE, TYPE and COUNT differ in length");
  std::uint64_t point_size = 0, values = 0;
  for (std::size_t f = 0; f < h.fields.size(); ++f) {
    const std::string& s = sizes[f];
    const std::string& t = types[f];
    if (!(s == "1" || s == "2" || s == "4" || s == "8") || !(t == "I" || t == "U" || t == "F") ||
        (t == "F" && !(s == "4" || s == "8")))
      throwInputError(path, 0, "PCD field '" + h.fields[f] + "' has SIZE " + s + " TYPE " + t);
    const std::uint64_t c = parseCount(path, 0, counts[f], "COUNT");
    if (c == 0 || c > 4096) throwInputError(path, 0, "PCD field '" + h.fields[f] + "' has COUNT " + counts[f]);
    point_size += c * std::stoull(s);
    values += c;
  }
  if (values > 65536) throwInputError(path, 0, "PCD point has more than 65536 values");
  for (const char* axis : {"x", "y", "z"})
    if (!has(h.fields, axis)) throwInputError(path, 0, std::string("PCD has no field ") + axis);
  if (height != 0 && width > kMaxCount / height)
    throwInputError(path, 0, "PCD WIDTH x HEIGHT is beyond any real cloud");
  if (!have_width) throwInputError(path, 0, "PCD header has no WIDTH");
  if (!have_points) h.points = width * height;
  if (width * height != h.points) throwInputError(path, 0, "PCD header: WIDTH x HEIGHT is not POINTS");
  const std::uint64_t data = p.size - end;
  if (h.format == "ascii") {
    // Every value needs at least one character and a separator.
    if (h.points * values * 2 > data + 1)
      throwInputError(path, data_line, "header claims " + std::to_string(h.points) + " points, the file holds fewer");
  } else if (h.format == "binary") {
    if (h.points * point_size > data)
      throwInputError(path, data_line,
                      "header claims " + std::to_string(h.points) + " points (" +
                          std::to_string(h.points * point_size) + " bytes), the file holds " + std::to_string(data));
  } else if (h.format == "binary_compressed") {
    if (data < 8) throwInputError(path, data_line, "compressed data is cut short");
    std::uint32_t sizes_le[2] = {0, 0};
    if (p.bytes.size() < end + 8) throwInputError(path, data_line, "header too long to check");
    std::memcpy(sizes_le, p.bytes.data() + end, 8);
    if (sizes_le[0] > data - 8) throwInputError(path, data_line, "compressed size exceeds the file");
    if (sizes_le[1] != h.points * point_size)
      throwInputError(path, data_line, "uncompressed size does not match POINTS x point size");
  } else {
    throwInputError(path, data_line, "unknown PCD DATA kind '" + h.format + "'");
  }
  return h;
}

CloudHeader checkPlyFile(const std::string& path, const std::string& open_as) {
  const Prefix p = readPrefix(path, open_as);
  if (p.bytes.compare(0, 3, "ply") != 0 || p.bytes.size() < 4 || (p.bytes[3] != '\n' && p.bytes[3] != '\r'))
    throwInputError(path, 1, "not a PLY file (no 'ply' magic)");
  std::size_t end = 0;
  const auto lines = headerLines(
      path, p, [](const std::string& l) { return words(l) == std::vector<std::string>{"end_header"}; }, end);
  CloudHeader h;
  for (std::size_t i = 1; i + 1 < lines.size(); ++i) {
    const auto line_no = static_cast<std::int64_t>(i + 1);
    const auto w = words(lines[i]);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") {
      const std::size_t at = lines[i].find(w[0]) + w[0].size();
      h.comments.push_back(at < lines[i].size() ? lines[i].substr(at + 1) : "");
    } else if (w[0] == "format" && w.size() == 3) {
      if (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian")
        throwInputError(path, line_no, "unknown PLY format '" + w[1] + "'");
      h.format = w[1];
    } else if (w[0] == "element" && w.size() == 3) {
      h.elements.push_back({w[1], parseCount(path, line_no, w[2], "element count"), {}});
    } else if (w[0] == "property" && !h.elements.empty()) {
      auto& props = h.elements.back().properties;
      if (w.size() == 3 && plyTypeSize(w[1]) != 0) {
        props.push_back({w[2], w[1], ""});
      } else if (w.size() == 5 && w[1] == "list") {
        const bool integral = plyTypeSize(w[2]) != 0 && w[2].find("float") == std::string::npos && w[2] != "double";
        if (!integral || plyTypeSize(w[3]) == 0)
          throwInputError(path, line_no, "malformed PLY list property '" + lines[i] + "'");
        props.push_back({w[4], w[3], w[2]});
      } else {
        throwInputError(path, line_no, "malformed PLY property '" + lines[i] + "'");
      }
    } else {
      throwInputError(path, line_no, "not a PLY header line: '" + lines[i].substr(0, 60) + "'");
    }
  }
  if (h.format.empty()) throwInputError(path, 2, "PLY header has no format line");
  const auto vertex =
      std::find_if(h.elements.begin(), h.elements.end(), [](const PlyElement& e) { return e.name == "vertex"; });
  if (vertex == h.elements.end()) throwInputError(path, 0, "PLY has no vertex element");
  for (const auto& prop : vertex->properties) {
    if (!prop.list_count.empty()) throwInputError(path, 0, "PLY vertex property '" + prop.name + "' is a list");
    h.fields.push_back(prop.name);
  }
  for (const char* axis : {"x", "y", "z"})
    if (!has(h.fields, axis)) throwInputError(path, 0, std::string("PLY vertex has no property ") + axis);
  h.points = vertex->count;
  // Every element needs at least its scalars and list counts (binary), or one
  // character and a separator per property (ASCII): the file must hold that.
  const std::uint64_t data = p.size - end;
  std::uint64_t need = 0;
  for (const auto& e : h.elements) {
    if (e.properties.empty() && e.count > 0) throwInputError(path, 0, "PLY element '" + e.name + "' has no properties");
    std::uint64_t least = 0;
    for (const auto& prop : e.properties)
      least += h.format == "ascii" ? 2 : plyTypeSize(prop.list_count.empty() ? prop.type : prop.list_count);
    need += e.count * least;
    if (need > data + 1)
      throwInputError(path, 0,
                      "header claims " + std::to_string(e.count) + " " + e.name + " elements, more than the file's " +
                          std::to_string(data) + " data bytes hold");
  }
  return h;
}

std::string pivotalComment(const CloudHeader& header) {
  for (const auto& c : header.comments)
    if (c.rfind("pivotal {", 0) == 0) return c.substr(8);
  return {};
}

}  // namespace pivotal::io::detail
