#include "ndi_csv_row.h"

#include <cmath>
#include <cstring>

#include "plus_fields.h"
#include "text_scan.h"

namespace pivotal::io::detail {

namespace {

// Bounds that keep a hostile row from asking for unbounded work or memory:
// NDI trackers have at most a few dozen ports and markers per tool.
constexpr std::int64_t kMaxTools = 1024;
constexpr std::int64_t kMaxMarkers = 4096;
constexpr int kMaxFixed = 64;
// |T| beyond this is one of NDI's sentinels (-3.697314E28), not a position.
constexpr double kSentinel = 1e20;

// Splits a comma-separated row field by field; the fields are trimmed.
class Fields {
 public:
  explicit Fields(std::string_view line) : p_(line.data()), end_(line.data() + line.size()) {}
  bool next(std::string_view& field) {
    if (done_) return false;
    // Fields are a few bytes: a plain loop beats a call to memchr.
    const char* stop = p_;
    while (stop < end_ && *stop != ',') ++stop;
    field = trim(std::string_view(p_, static_cast<std::size_t>(stop - p_)));
    done_ = stop == end_;
    p_ = done_ ? end_ : stop + 1;
    ++column_;
    return true;
  }
  [[nodiscard]] int column() const { return column_; }

 private:
  const char* p_;
  const char* end_;
  int column_ = 0;
  bool done_ = false;
};

bool equalsNoCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if ((a[i] | 0x20) != (b[i] | 0x20)) return false;
  return true;
}

bool isPortLabel(std::string_view f) { return f.size() >= 4 && equalsNoCase(f.substr(0, 4), "port"); }

bool number(std::string_view f, double& v) {
  const NumberList n = parseNumbers(f, &v, 1, false);
  return n.bad.empty() && n.count == 1;
}

std::int64_t count(std::string_view f, std::int64_t max, int column, const char* what) {
  double v = 0.0;
  if (!number(f, v) || v < 0.0 || v > static_cast<double>(max) || v != std::floor(v))
    throw NdiRowError("column " + std::to_string(column) + ": " + what + " '" + std::string(f) +
                      "' is not a whole number from 0 to " + std::to_string(max));
  return static_cast<std::int64_t>(v);
}

}  // namespace

NdiGroupLayout parseNdiHeader(std::string_view line) {
  Fields fields(line);
  std::string_view f;
  if (!fields.next(f) || !equalsNoCase(f, "tools"))
    throw NdiRowError("expected the header line 'Tools,Port ...,Frame,...' of an NDI Track CSV export");
  if (!fields.next(f) || !isPortLabel(f)) throw NdiRowError("header: the second column should be a port label");
  NdiGroupLayout l;
  const auto set = [&](int& slot, int at) {
    if (slot < 0) slot = at;
  };
  for (int at = 1; fields.next(f); ++at) {
    if (isPortLabel(f)) break;  // the next tool's group
    const std::string name = toLower(f);
    if (name == "frame")
      set(l.frame, at);
    else if (startsWith(name, "time"))
      set(l.time, at);
    else if (name == "state" && l.markers < 0)
      set(l.state, at);
    else if (name == "q0")
      set(l.q0, at);
    else if (name == "qx")
      set(l.qx, at);
    else if (name == "qy")
      set(l.qy, at);
    else if (name == "qz")
      set(l.qz, at);
    else if (name == "tx" && l.markers < 0)
      set(l.tx, at);
    else if (name == "ty" && l.markers < 0)
      set(l.ty, at);
    else if (name == "tz" && l.markers < 0)
      set(l.tz, at);
    else if (name == "rx" || name == "ry" || name == "rz")
      throw NdiRowError("header: Euler angle (Rx,Ry,Rz) exports are not supported; export quaternions (Q0,Qx,Qy,Qz)");
    else if (name == "markers" && l.markers < 0) {
      l.markers = at;
      l.fixed = at + 1;
      break;  // marker columns follow, as many as each row says
    }
    l.fixed = at + 1;
  }
  for (const auto& [slot, name] : {std::pair{l.state, "State"},
                                   {l.q0, "Q0"},
                                   {l.qx, "Qx"},
                                   {l.qy, "Qy"},
                                   {l.qz, "Qz"},
                                   {l.tx, "Tx"},
                                   {l.ty, "Ty"},
                                   {l.tz, "Tz"}})
    if (slot < 0) throw NdiRowError(std::string("header: no ") + name + " column in the first tool's group");
  if (l.fixed > kMaxFixed) throw NdiRowError("header: more than " + std::to_string(kMaxFixed) + " columns per tool");
  return l;
}

void parseNdiRow(std::string_view line, const NdiGroupLayout& l, std::vector<NdiGroup>& groups) {
  Fields fields(line);
  std::string_view f;
  fields.next(f);
  const std::int64_t tools = count(f, kMaxTools, 1, "tool count");
  groups.resize(static_cast<std::size_t>(tools));
  std::string_view v[kMaxFixed];
  for (NdiGroup& g : groups) {
    for (int i = 0; i < l.fixed; ++i)
      if (!fields.next(v[i]))
        throw NdiRowError("row ends inside a tool group (" + std::to_string(tools) + " tools declared)");
    const int base = fields.column() - l.fixed + 1;  // column of the label
    if (!isPortLabel(v[0]))
      throw NdiRowError("column " + std::to_string(base) + ": expected a port label ('Port ...'), found '" +
                        std::string(v[0]) + "'");
    g.label = v[0];
    g.has_frame = l.frame >= 0 && number(v[l.frame], g.frame_number);
    g.has_time = l.time >= 0 && number(v[l.time], g.time_s);
    g.status = PoseStatus::kInvalid;
    g.tracker_from_tool.setIdentity();
    // Missing, Too Few Markers, ...: the pose columns hold sentinels or nothing.
    if (equalsNoCase(v[l.state], "ok")) {
      double q[7];
      const int cols[7] = {l.q0, l.qx, l.qy, l.qz, l.tx, l.ty, l.tz};
      for (int k = 0; k < 7; ++k)
        if (!number(v[cols[k]], q[k]))
          throw NdiRowError("column " + std::to_string(base + cols[k]) + ": '" + std::string(v[cols[k]]) +
                            "' is not a number");
      Eigen::Matrix3d r;
      g.status = rotationFromQuaternion(q[0], q[1], q[2], q[3], r);  // scalar first (Q0 = w)
      const Eigen::Vector3d t(q[4], q[5], q[6]);
      if (g.status == PoseStatus::kOk && !t.allFinite()) g.status = PoseStatus::kNonFinite;
      if (g.status == PoseStatus::kOk && t.cwiseAbs().maxCoeff() >= kSentinel) g.status = PoseStatus::kInvalid;
      if (g.status == PoseStatus::kOk) {
        g.tracker_from_tool.linear() = r;
        g.tracker_from_tool.translation() = t;
      }
    }
    if (l.markers < 0) continue;
    const std::int64_t markers = count(v[l.markers], kMaxMarkers, base + l.markers, "marker count");
    for (std::int64_t m = 0; m < 4 * markers; ++m)
      if (!fields.next(f))
        throw NdiRowError("row ends inside the markers of tool '" + std::string(g.label) + "' (" +
                          std::to_string(markers) + " declared)");
  }
  // Exports may end a row with a separator; anything else is not this layout.
  while (fields.next(f))
    if (!f.empty())
      throw NdiRowError("column " + std::to_string(fields.column()) + ": '" + std::string(f) + "' after the last of " +
                        std::to_string(tools) + " tool groups");
}

NdiPortLabel splitPortLabel(std::string_view label) {
  NdiPortLabel out;
  std::string_view rest = trim(label.substr(4));  // after "Port"
  const std::size_t colon = rest.find(':');
  out.port = std::string(trim(rest.substr(0, colon)));
  if (colon == std::string_view::npos) return out;
  rest = rest.substr(colon + 1);
  std::size_t sn = std::string_view::npos;
  for (std::size_t i = 0; i + 4 <= rest.size(); ++i)
    if (equalsNoCase(rest.substr(i, 4), "s/n:")) {
      sn = i;
      break;
    }
  out.name = std::string(trim(rest.substr(0, sn)));
  if (sn != std::string_view::npos) out.serial = std::string(trim(rest.substr(sn + 4)));
  return out;
}

}  // namespace pivotal::io::detail
