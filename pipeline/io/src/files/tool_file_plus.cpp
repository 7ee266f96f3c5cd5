// A PLUS calibration as a tool file: the `<Transform From=... To=... Matrix=...>`
// element between a stylus tip and its sensor, anywhere in a PLUS device set
// configuration or a calibration results XML. Parsed with pugixml.

#include <cmath>
#include <pugixml.hpp>
#include <sstream>

#include "pivotal/cal/pose.h"
#include "pivotal/io/error.h"
#include "pivotal/io/tool_file.h"

namespace pivotal::io {
namespace {

bool endsWith(const std::string& s, const std::string& tail) {
  return s.size() > tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// The tool of a tip transform: "Stylus" for From="StylusTip" To="Stylus" (or
// the reverse); empty when the element does not join a tip to its tool.
std::string tipToolOf(const std::string& from, const std::string& to) {
  if (endsWith(from, "Tip") && from.substr(0, from.size() - 3) == to) return to;
  if (endsWith(to, "Tip") && to.substr(0, to.size() - 3) == from) return from;
  return {};
}

std::string describe(const pugi::xml_node& n) {
  return std::string("<Transform From=\"") + n.attribute("From").value() + "\" To=\"" + n.attribute("To").value() +
         "\">";
}

// The 16 numbers of a PLUS Matrix attribute, row-major.
Pose parseMatrix(const pugi::xml_node& n, const std::string& path) {
  const std::string where = describe(n);
  std::istringstream in(n.attribute("Matrix").value());
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    double v = 0.0;
    if (!(in >> v) || !std::isfinite(v))
      throwInputError(path, 0, where + " Matrix: expected 16 finite numbers, got " + std::to_string(i));
    m(i / 4, i % 4) = v;
  }
  std::string extra;
  if (in >> extra) throwInputError(path, 0, where + " Matrix: more than 16 numbers");
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throwInputError(path, 0, where + " Matrix: last row must be 0 0 0 1");
  Pose pose = Pose::Identity();
  pose.linear() = m.topLeftCorner<3, 3>();
  pose.translation() = m.topRightCorner<3, 1>();
  if (sanitizePose(pose) != PoseStatus::kOk)
    throwInputError(path, 0, where + " Matrix: the rotation is not a rotation (not orthonormal, or a reflection)");
  return pose;
}

}  // namespace

ToolCalibration parsePlusToolXml(const std::string& text, const std::string& path, const std::string& tool) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(text.data(), text.size());
  if (!parsed)
    throwInputError(
        path, 0, std::string("not valid XML at byte ") + std::to_string(parsed.offset) + ": " + parsed.description());
  std::vector<pugi::xml_node> candidates;
  std::string seen;
  for (const pugi::xpath_node& x : doc.select_nodes("//Transform[@From and @To]")) {
    const pugi::xml_node n = x.node();
    const std::string of = tipToolOf(n.attribute("From").value(), n.attribute("To").value());
    if (of.empty()) continue;
    seen += (seen.empty() ? "" : ", ") + describe(n);
    if (tool.empty() || of == tool) candidates.push_back(n);
  }
  if (candidates.empty())
    throwInputError(path, 0,
                    "no <Transform> between a tool tip and " + (tool.empty() ? "its tool" : "tool '" + tool + "'") +
                        " (From=\"" + (tool.empty() ? "StylusTip" : tool + "Tip") + "\" To=\"" +
                        (tool.empty() ? "Stylus" : tool) + "\")" + (seen.empty() ? "" : "; the file has " + seen));
  if (candidates.size() > 1)
    throwInputError(path, 0, "several tip transforms (" + seen + "): name the tool with --tool");
  const pugi::xml_node n = candidates.front();
  const std::string from = n.attribute("From").value();
  const std::string to = n.attribute("To").value();
  const Pose m = parseMatrix(n, path);
  // From="StylusTip" To="Stylus" is stylus_from_tip: its translation is the
  // tip in the sensor frame, p. The other direction is tip_from_stylus, whose
  // inverse gives p = -Rᵀ t.
  const bool tip_to_tool = endsWith(from, "Tip");
  ToolCalibration t;
  t.kind = "PLUS XML";
  t.path = path;
  t.tool = tip_to_tool ? to : from;
  t.tip_offset_mm = tip_to_tool ? Eigen::Vector3d(m.translation()) : Eigen::Vector3d(m.inverse().translation());
  t.warnings.push_back(path +
                       ": a PLUS calibration carries no covariance of the tip offset: its uncertainty is "
                       "not counted in the landmarks' uncertainty");
  if (n.attribute("Error"))
    t.warnings.push_back(path + ": PLUS calibration error " + n.attribute("Error").value() + " mm (" + describe(n) +
                         ")");
  return t;
}

}  // namespace pivotal::io
