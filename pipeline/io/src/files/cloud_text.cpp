#include "cloud_text.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "pivotal/io/json_util.h"

namespace pivotal::io::detail {

std::string metadataJson(const CloudMetadata& m) {
  const nlohmann::json j = {
      {"frame", m.frame}, {"tip_radius_mm", m.tip_radius_mm}, {"tool", m.tool}, {"source", m.source}};
  return dumpJson(j);
}

double firstTime(const std::vector<CloudPoint>& points) {
  for (const CloudPoint& p : points)
    if (std::isfinite(p.timestamp_s)) return p.timestamp_s;
  return 0.0;
}

// PCL's PLY writer prints double properties in ASCII with 6 significant
// digits whatever precision it is given (an epoch timestamp loses its
// seconds), and refuses a cloud without points; ASCII PLY and empty clouds
// are therefore written here: a header and one line per point, 17 digits.
std::string plyOfOurOwn(const std::vector<CloudPoint>& points, const CloudMetadata& meta, bool ascii) {
  std::string out = std::string("ply\nformat ") + (ascii ? "ascii" : "binary_little_endian") + " 1.0\n" +
                    "comment pivotal " + metadataJson(meta) + "\nelement vertex " + std::to_string(points.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty double timestamp\n"
                    "property double frame\nproperty float distance\nproperty float scalar_time_from_first_s\n"
                    "property float scalar_frames_from_first\nproperty float scalar_distance\nend_header\n";
  char line[320];
  const double t0 = firstTime(points);
  const double f0 = points.empty() ? 0.0 : static_cast<double>(points.front().frame);
  for (const CloudPoint& p : points) {
    const auto as_float = [](double v) { return static_cast<double>(static_cast<float>(v)); };
    std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.17g %.17g %.9g %.9g %.9g %.9g\n", as_float(p.position_mm.x()),
                  as_float(p.position_mm.y()), as_float(p.position_mm.z()), p.timestamp_s, static_cast<double>(p.frame),
                  static_cast<double>(p.distance_mm), as_float(p.timestamp_s - t0),
                  as_float(static_cast<double>(p.frame) - f0), static_cast<double>(p.distance_mm));
    out += line;
  }
  return out;
}

}  // namespace pivotal::io::detail
