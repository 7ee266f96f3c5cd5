#include <algorithm>
#include <cctype>
#include <functional>
#include <optional>
#include <string_view>

#include "pivotal/io/error.h"
#include "pivotal/io/table_reader.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

constexpr const char* kTokens =
    "x y z, qw qx qy qz (q0 = qw), r11..r33, azimuth|az elevation|el roll|ro, time|t|clock (seconds or clock text), "
    "hour minute second ms us, "
    "frame, station, trigger, _|skip; a pose token may name its tool, Stylus:x";

// The canonical name of a layout token (q0 is qw, az is azimuth), "" for an
// unused column, or nullopt when it is no token.
std::optional<std::string> canonicalToken(const std::string& token) {
  static const std::vector<std::pair<const char*, const char*>> aliases = {{"_", ""},
                                                                           {"skip", ""},
                                                                           {"q0", "qw"},
                                                                           {"az", "azimuth"},
                                                                           {"el", "elevation"},
                                                                           {"ro", "roll"},
                                                                           {"t", "time"},
                                                                           {"clock", "time"},
                                                                           {"min", "minute"},
                                                                           {"sec", "second"},
                                                                           {"hours", "hour"},
                                                                           {"minutes", "minute"},
                                                                           {"seconds", "second"},
                                                                           {"timestamp", "time"},
                                                                           {"datetime", "time"},
                                                                           {"iso", "time"},
                                                                           {"iso8601", "time"},
                                                                           {"hh", "hour"},
                                                                           {"ss", "second"},
                                                                           {"msec", "ms"},
                                                                           {"millisecond", "ms"},
                                                                           {"milliseconds", "ms"},
                                                                           {"usec", "us"},
                                                                           {"microsecond", "us"},
                                                                           {"microseconds", "us"}};
  for (const auto& [alias, name] : aliases)
    if (token == alias) return std::string(name);
  static const std::vector<std::string> names = {
      "x",    "y",    "z",      "qw",     "qx", "qy", "qz",    "azimuth", "elevation", "roll",
      "time", "hour", "minute", "second", "ms", "us", "frame", "station", "trigger"};
  if (std::find(names.begin(), names.end(), token) != names.end()) return token;
  if (token.size() == 3 && token[0] == 'r' && token[1] >= '1' && token[1] <= '3' && token[2] >= '1' && token[2] <= '3')
    return token;
  return std::nullopt;
}

bool isPoseToken(const std::string& t) {
  return t == "x" || t == "y" || t == "z" || t == "qw" || t == "qx" || t == "qy" || t == "qz" || t == "azimuth" ||
         t == "elevation" || t == "roll" || (t.size() == 3 && t[0] == 'r');
}

// The slot a pose token fills in its group.
int* poseSlot(TablePoseColumns& p, const std::string& t) {
  if (t == "x") return &p.x;
  if (t == "y") return &p.y;
  if (t == "z") return &p.z;
  if (t == "qw") return &p.qw;
  if (t == "qx") return &p.qx;
  if (t == "qy") return &p.qy;
  if (t == "qz") return &p.qz;
  if (t == "azimuth") return &p.azimuth;
  if (t == "elevation") return &p.elevation;
  if (t == "roll") return &p.roll;
  return &p.r[static_cast<std::size_t>((t[1] - '1') * 3 + (t[2] - '1'))];
}

// The slot a token shared by all groups fills.
int* sharedSlot(TableLayout& l, const std::string& t) {
  if (t == "time") return &l.time;
  if (t == "hour") return &l.hour;
  if (t == "minute") return &l.minute;
  if (t == "second") return &l.second;
  if (t == "ms") return &l.ms;
  if (t == "us") return &l.us;
  if (t == "frame") return &l.frame;
  if (t == "station") return &l.station;
  return &l.trigger;
}

int countSet(std::initializer_list<int> slots) {
  return static_cast<int>(std::count_if(slots.begin(), slots.end(), [](int s) { return s >= 0; }));
}

// Checks one group's pose columns and sets its rotation form.
void finishPose(TablePoseColumns& p, const std::function<void(const std::string&)>& fail) {
  const std::string who = p.group.empty() ? "" : " (tool " + p.group + ")";
  if (countSet({p.x, p.y, p.z}) != 3) fail("needs all of x,y,z" + who);
  const int q = countSet({p.qw, p.qx, p.qy, p.qz});
  const int r = countSet({p.r[0], p.r[1], p.r[2], p.r[3], p.r[4], p.r[5], p.r[6], p.r[7], p.r[8]});
  const int e = countSet({p.azimuth, p.elevation, p.roll});
  if ((q != 0 && q != 4) || (r != 0 && r != 9) || (e != 0 && e != 3))
    fail("incomplete rotation" + who +
         ": a quaternion needs qw,qx,qy,qz, a matrix r11..r33, Euler angles azimuth,elevation,roll");
  if ((q != 0) + (r != 0) + (e != 0) != 1)
    fail("give the rotation exactly one way" + who +
         ": quaternion (qw,qx,qy,qz), matrix (r11..r33) or Euler angles (azimuth,elevation,roll)");
  p.rotation = q != 0   ? TablePoseColumns::Rotation::kQuaternion
               : r != 0 ? TablePoseColumns::Rotation::kMatrix
                        : TablePoseColumns::Rotation::kEuler;
}

// Lower-case letters and digits of a header name: "Sample:" is "sample".
std::string normalName(std::string_view name) {
  std::string n;
  for (const char c : name)
    if (std::isalnum(static_cast<unsigned char>(c)) != 0)
      n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return n;
}

// What header names stand for (normalName form), shared columns first.
const std::vector<std::pair<std::string, std::vector<std::string>>>& sharedNames() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> names = {
      {"time", {"time", "t", "timestamp", "timestamps", "times", "timesec", "clock", "systemtime", "datetime"}},
      {"frame",
       {"frame", "frames", "sample", "samples", "framenumber", "frameno", "framenr", "sampleno", "samplenumber",
        "index", "idx"}},
      {"station", {"station", "sensor"}},
      {"trigger", {"trigger", "button", "switch", "pedal"}},
      {"hour", {"hour", "hours", "hr", "hh"}},
      {"minute", {"minute", "minutes", "min", "mins"}},
      {"second", {"second", "seconds", "sec", "secs", "ss"}},
      {"ms", {"ms", "msec", "msecs", "millisecond", "milliseconds", "millis"}},
      {"us", {"us", "usec", "usecs", "microsecond", "microseconds"}},
  };
  return names;
}

const std::vector<std::pair<std::string, std::vector<std::string>>>& poseNames() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> names = [] {
    std::vector<std::pair<std::string, std::vector<std::string>>> n = {
        {"x", {"x", "posx", "positionx", "tx", "px", "xmm", "xcm", "xin"}},
        {"y", {"y", "posy", "positiony", "ty", "py", "ymm", "ycm", "yin"}},
        {"z", {"z", "posz", "positionz", "tz", "pz", "zmm", "zcm", "zin"}},
        {"qw", {"qw", "q0", "qo", "quatw", "w"}},
        {"qx", {"qx", "quatx"}},
        {"qy", {"qy", "quaty"}},
        {"qz", {"qz", "quatz"}},
        {"azimuth", {"azimuth", "az"}},
        {"elevation", {"elevation", "el"}},
        {"roll", {"roll", "ro"}},
    };
    for (char i = '1'; i <= '3'; ++i)
      for (char j = '1'; j <= '3'; ++j) n.push_back({std::string{'r', i, j}, {std::string{'r', i, j}}});
    return n;
  }();
  return names;
}

std::string poseTokenOf(const std::string& n) {
  for (const auto& [token, names] : poseNames())
    if (std::find(names.begin(), names.end(), n) != names.end()) return token;
  return {};
}

}  // namespace

std::vector<int> TablePoseColumns::fields() const {
  std::vector<int> f = {x, y, z};
  switch (rotation) {
    case Rotation::kQuaternion:
      f.insert(f.end(), {qw, qx, qy, qz});
      break;
    case Rotation::kMatrix:
      f.insert(f.end(), r.begin(), r.end());
      break;
    case Rotation::kEuler:
      f.insert(f.end(), {azimuth, elevation, roll});
      break;
  }
  return f;
}

TableLayout parseTableLayout(const std::string& columns, const std::string& where, std::int64_t line) {
  const std::function<void(const std::string&)> fail = [&](const std::string& what) {
    throwInputError(where, line, "column layout '" + columns + "': " + what);
  };
  TableLayout l;
  std::string_view rest = columns;
  for (;;) {
    const std::size_t comma = rest.find(',');
    const std::string field(detail::trim(rest.substr(0, comma)));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    const std::size_t colon = field.rfind(':');
    const std::string group = colon == std::string::npos ? "" : std::string(detail::trim(field.substr(0, colon)));
    const std::string raw = detail::toLower(detail::trim(colon == std::string::npos ? field : field.substr(colon + 1)));
    if (raw.empty()) fail("empty column name (tokens: " + std::string(kTokens) + ")");
    const std::optional<std::string> token = canonicalToken(raw);
    if (!token) fail("unknown column '" + raw + "' (tokens: " + kTokens + ")");
    if (colon != std::string::npos && group.empty()) fail("'" + field + "': empty tool name before ':'");
    if (!group.empty() && !isPoseToken(*token))
      fail("'" + field + "': only pose columns (x, qw, r11, azimuth...) belong to a tool; " + raw +
           " is shared by the row");
    if (!token->empty()) {
      int* slot = nullptr;
      if (isPoseToken(*token)) {
        auto it =
            std::find_if(l.poses.begin(), l.poses.end(), [&](const TablePoseColumns& p) { return p.group == group; });
        if (it == l.poses.end()) {
          l.poses.push_back(TablePoseColumns{});
          l.poses.back().group = group;
          it = l.poses.end() - 1;
        }
        slot = poseSlot(*it, *token);
      } else {
        slot = sharedSlot(l, *token);
      }
      if (*slot >= 0) fail("column '" + field + "' given twice");
      *slot = l.columns;
    }
    l.tokens.push_back(*token);
    l.groups.push_back(token->empty() ? "" : group);
    if (++l.columns > 64) fail("more than 64 columns");
    if (comma == std::string_view::npos) break;
  }
  if (l.poses.empty()) fail("needs all of x,y,z");
  for (TablePoseColumns& p : l.poses) finishPose(p, fail);
  if (l.time >= 0 && l.hasClockParts())
    fail("give the time one way: a time column, or the clock parts hour,minute,second,ms,us");
  if (l.station >= 0 && l.poses.size() > 1) fail("a station column and several tools in one row do not go together");
  // FORMATS.md: a Polhemus layout defaults to inches, every other to mm.
  const bool euler = std::all_of(l.poses.begin(), l.poses.end(), [](const TablePoseColumns& p) {
    return p.rotation == TablePoseColumns::Rotation::kEuler;
  });
  l.default_units = euler ? LengthUnit::kInch : LengthUnit::kMillimetre;
  return l;
}

std::string tokenOfHeaderName(const std::string& name, const std::vector<std::pair<std::string, std::string>>& groups) {
  const std::string n = normalName(name);
  if (n.empty()) return {};
  for (const auto& [token, names] : sharedNames())
    if (std::find(names.begin(), names.end(), n) != names.end()) return token;
  for (const auto& [key, group] : groups) {
    const std::string k = normalName(key);
    if (k.empty() || n.size() <= k.size()) continue;
    if (n.compare(n.size() - k.size(), k.size(), k) == 0) {
      const std::string t = poseTokenOf(n.substr(0, n.size() - k.size()));
      if (!t.empty()) return group + ":" + t;
    }
    // A prefix only with a separator after it ("Stylus.x", "a_x"): "az"
    // is an azimuth, not z of tool a.
    const std::string lower = detail::toLower(detail::trim(name));
    if (lower.size() > k.size() && lower.compare(0, k.size(), k) == 0 &&
        std::isalnum(static_cast<unsigned char>(lower[k.size()])) == 0) {
      const std::string t = poseTokenOf(n.substr(k.size()));
      if (!t.empty()) return group + ":" + t;
    }
  }
  return groups.empty() ? poseTokenOf(n) : std::string();
}

}  // namespace pivotal::io
