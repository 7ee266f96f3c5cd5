// Reading labelled points: Slicer .mrk.json and .fcsv, and pivotal's own
// landmark JSON, each with the space it declares.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"
#include "pivotal/io/markups_io.h"
#include "text_scan.h"

namespace pivotal::io {
namespace {

using json = nlohmann::json;

// Landmark files hold tens of points, a few kB; 64 MiB is some hundred
// thousand points, far more than any landmark set (and a sparse 1 GiB file
// is refused before it is read).
constexpr std::size_t kMaxLandmarkFileBytes = std::size_t{64} << 20;

std::string slurp(const std::string& path) {
  return readSmallFile(path, "a markups or landmark file", kMaxLandmarkFileBytes);
}

json parseJson(const std::string& path) {
  try {
    return json::parse(slurp(path));
  } catch (const json::parse_error& e) {
    throwInputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
}

Eigen::Vector3d position(const json& j, const std::string& path, const std::string& ptr) {
  if (!j.is_array() || j.size() != 3) throwInputError(path, 0, ptr + ": expected 3 numbers");
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>()))
      throwInputError(path, 0, ptr + "/" + std::to_string(i) + ": expected a finite number");
    v[static_cast<Eigen::Index>(i)] = j[i].get<double>();
  }
  return v;
}

std::string stringAt(const json& obj, const char* key, const std::string& path, const std::string& ptr) {
  if (!obj.contains(key)) return {};
  if (!obj[key].is_string()) throwInputError(path, 0, ptr + "/" + key + ": expected a string");
  return obj[key].get<std::string>();
}

double optionalNumber(const json& obj, const char* key, const std::string& path, const std::string& ptr) {
  if (!obj.contains(key) || obj[key].is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!obj[key].is_number()) throwInputError(path, 0, ptr + "/" + key + ": expected a number");
  return obj[key].get<double>();
}

MarkupSet readMrkJson(const std::string& path) {
  const json root = parseJson(path);
  if (!root.is_object() || !root.contains("markups") || !root["markups"].is_array())
    throwInputError(path, 0, "/markups: missing (not a Slicer markups file)");
  MarkupSet set;
  for (std::size_t m = 0; m < root["markups"].size(); ++m) {
    const json& node = root["markups"][m];
    const std::string ptr = "/markups/" + std::to_string(m);
    if (!node.is_object()) throwInputError(path, 0, ptr + ": expected an object");
    // The schema's default space is LPS.
    std::string space = stringAt(node, "coordinateSystem", path, ptr);
    if (space.empty()) space = "LPS";
    if (space != "RAS" && space != "LPS")
      throwInputError(path, 0, ptr + "/coordinateSystem: '" + space + "' (expected RAS or LPS)");
    const std::string units = stringAt(node, "coordinateUnits", path, ptr);
    if (!units.empty() && units != "mm") throwInputError(path, 0, ptr + "/coordinateUnits: '" + units + "' (only mm)");
    MarkupSet part;
    part.space = space;
    if (node.contains("controlPoints")) {
      const json& cps = node["controlPoints"];
      if (!cps.is_array()) throwInputError(path, 0, ptr + "/controlPoints: expected an array");
      for (std::size_t i = 0; i < cps.size(); ++i) {
        const std::string cptr = ptr + "/controlPoints/" + std::to_string(i);
        if (!cps[i].is_object()) throwInputError(path, 0, cptr + ": expected an object");
        const std::string status = stringAt(cps[i], "positionStatus", path, cptr);
        if (status == "undefined" || status == "missing") continue;  // not placed: no position
        if (!cps[i].contains("position")) throwInputError(path, 0, cptr + "/position: missing");
        part.points.push_back({stringAt(cps[i], "label", path, cptr),
                               position(cps[i]["position"], path, cptr + "/position"),
                               stringAt(cps[i], "description", path, cptr)});
      }
    }
    if (set.space.empty()) set.space = space;
    for (const MarkupPoint& p : inSpace(part, set.space).points) set.points.push_back(p);
  }
  if (set.space.empty()) set.space = "LPS";
  return set;
}

MarkupSet readLandmarkJson(const std::string& path) {
  const json root = parseJson(path);
  if (!root.is_object() || !root.contains("landmarks") || !root["landmarks"].is_array())
    throwInputError(path, 0, "/landmarks: missing (not a pivotal landmark file)");
  MarkupSet set;
  set.frame = root.contains("frame") && root["frame"].is_string() ? root["frame"].get<std::string>() : "tracker";
  for (std::size_t i = 0; i < root["landmarks"].size(); ++i) {
    const json& l = root["landmarks"][i];
    const std::string ptr = "/landmarks/" + std::to_string(i);
    if (!l.is_object()) throwInputError(path, 0, ptr + ": expected an object");
    if (!l.contains("position_mm")) throwInputError(path, 0, ptr + "/position_mm: missing");
    MarkupPoint p{stringAt(l, "label", path, ptr), position(l["position_mm"], path, ptr + "/position_mm"), {}};
    p.uncertainty_mm = optionalNumber(l, "uncertainty_mm", path, ptr);
    p.systematic_uncertainty_mm = optionalNumber(l, "systematic_uncertainty_mm", path, ptr);
    set.points.push_back(p);
  }
  return set;
}

// Splits one CSV line; a field in double quotes may hold commas, and "" is a
// quote. (A dozen lines: no Debian CSV library is worth a dependency here.)
std::vector<std::string> splitCsv(const std::string& line, const std::string& path, std::int64_t n) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
      out.back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  if (quoted) throwInputError(path, n, "unterminated quote");
  return out;
}

MarkupSet readFcsv(const std::string& path) {
  std::istringstream in(slurp(path));
  MarkupSet set;
  set.space = "RAS";  // Slicer 3 files have no CoordinateSystem line and are RAS
  std::vector<std::string> columns = {"id", "x",   "y",   "z",    "ow",    "ox",   "oy",
                                      "oz", "vis", "sel", "lock", "label", "desc", "associatedNodeID"};
  std::string line;
  for (std::int64_t n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string text(detail::trim(line));
    if (text.empty()) continue;
    if (text[0] == '#') {
      const std::size_t eq = text.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = detail::toLower(detail::trim(std::string_view(text).substr(1, eq - 1)));
      const std::string value(detail::trim(std::string_view(text).substr(eq + 1)));
      if (key == "coordinatesystem") {
        const std::string v = detail::toLower(value);
        if (v == "0" || v == "ras")
          set.space = "RAS";
        else if (v == "1" || v == "lps")
          set.space = "LPS";
        else
          throwInputError(path, n, "CoordinateSystem '" + value + "' (expected 0, 1, RAS or LPS)");
      } else if (key == "columns") {
        columns = splitCsv(value, path, n);
        for (std::string& c : columns) c = detail::toLower(detail::trim(c));
      }
      continue;
    }
    const auto col = [&](const char* name) -> int {
      for (std::size_t i = 0; i < columns.size(); ++i)
        if (columns[i] == name) return static_cast<int>(i);
      return -1;
    };
    const int cx = col("x"), cy = col("y"), cz = col("z"), cl = col("label"), cd = col("desc");
    if (cx < 0 || cy < 0 || cz < 0) throwInputError(path, n, "the columns line names no x, y and z");
    const std::vector<std::string> f = splitCsv(line, path, n);
    MarkupPoint p;
    for (const int c : {cx, cy, cz}) {
      if (static_cast<std::size_t>(c) >= f.size())
        throwInputError(path, n,
                        "expected at least " + std::to_string(c + 1) + " fields, got " + std::to_string(f.size()));
      char* end = nullptr;
      const std::string field(detail::trim(f[static_cast<std::size_t>(c)]));
      const double v = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || !std::isfinite(v))
        throwInputError(path, n,
                        "column " + columns[static_cast<std::size_t>(c)] + ": '" + field + "' is not a number");
      p.position_mm[c == cx ? 0 : c == cy ? 1 : 2] = v;
    }
    if (cl >= 0 && static_cast<std::size_t>(cl) < f.size()) p.label = f[static_cast<std::size_t>(cl)];
    if (cd >= 0 && static_cast<std::size_t>(cd) < f.size()) p.description = f[static_cast<std::size_t>(cd)];
    set.points.push_back(p);
  }
  return set;
}

// label,x,y,z per line; a first line that is not numbers is a header naming
// the columns (label or name, x, y, z, in any order). No declared space.
MarkupSet readLandmarkCsv(const std::string& path) {
  std::istringstream in(slurp(path));
  MarkupSet set;
  int cl = 0, cx = 1, cy = 2, cz = 3;
  bool first = true;
  std::string line;
  for (std::int64_t n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    const std::string text(detail::trim(line));
    if (text.empty() || text[0] == '#') continue;
    std::vector<std::string> f = splitCsv(line, path, n);
    for (std::string& v : f) v = std::string(detail::trim(v));
    const auto number = [&](int c, double* out) {
      if (c < 0 || static_cast<std::size_t>(c) >= f.size()) return false;
      const std::string& v = f[static_cast<std::size_t>(c)];
      char* end = nullptr;
      *out = std::strtod(v.c_str(), &end);
      return !v.empty() && *end == '\0' && std::isfinite(*out);
    };
    double x = 0, y = 0, z = 0;
    if (first) {
      first = false;
      if (!number(cx, &x)) {  // a header row
        cl = cx = cy = cz = -1;
        for (std::size_t i = 0; i < f.size(); ++i) {
          const std::string h = detail::toLower(f[i]);
          const int ii = static_cast<int>(i);
          if (h == "label" || h == "name")
            cl = ii;
          else if (h == "x" || h == "x_mm")
            cx = ii;
          else if (h == "y" || h == "y_mm")
            cy = ii;
          else if (h == "z" || h == "z_mm")
            cz = ii;
        }
        if (cl < 0 || cx < 0 || cy < 0 || cz < 0)
          throwInputError(path, n, "header row must name the columns label, x, y and z");
        continue;
      }
    }
    const std::size_t need = static_cast<std::size_t>(std::max({cl, cx, cy, cz})) + 1;
    if (f.size() < need)
      throwInputError(path, n,
                      "expected " + std::to_string(need) + " fields (label,x,y,z), got " + std::to_string(f.size()));
    const char* names[] = {"x", "y", "z"};
    const int cols[] = {cx, cy, cz};
    double* outs[] = {&x, &y, &z};
    for (int k = 0; k < 3; ++k)
      if (!number(cols[k], outs[k]))
        throwInputError(
            path, n,
            std::string("column ") + names[k] + ": '" + f[static_cast<std::size_t>(cols[k])] + "' is not a number");
    set.points.push_back({f[static_cast<std::size_t>(cl)], Eigen::Vector3d(x, y, z), {}});
  }
  return set;
}

}  // namespace

MarkupSet readMarkups(const std::string& path) {
  requireRegularFile(path, "a markups or landmark file");
  const std::string ext = outputExtension(path);
  if (ext == ".mrk.json") return readMrkJson(path);
  if (ext == ".fcsv") return readFcsv(path);
  if (ext == ".json") return readLandmarkJson(path);
  if (ext == ".csv") return readLandmarkCsv(path);
  throwInputError(path, 0, "unknown landmark file type '" + ext + "' (.mrk.json, .fcsv, .json or .csv)");
}

}  // namespace pivotal::io
