// Writing Slicer markups (.mrk.json, .fcsv). The numbers are written in the
// space the set declares, and that space is written into the file.

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "pivotal/io/atomic_file.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/markups_io.h"

namespace pivotal::io {
namespace {

using json = nlohmann::ordered_json;

void requireSpace(const MarkupSet& set, const std::string& path) {
  if (set.space != "RAS" && set.space != "LPS")
    throw std::invalid_argument(path + ": a Slicer file needs the space RAS or LPS, not '" + set.space + "'");
}

// An fcsv field: quoted when it holds a comma or a quote (quotes doubled).
std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

}  // namespace

MarkupSet inSpace(const MarkupSet& set, const std::string& space) {
  if (space != "RAS" && space != "LPS") throw std::invalid_argument("unknown space '" + space + "' (RAS or LPS)");
  const std::string from = set.space.empty() ? "RAS" : set.space;
  MarkupSet out = set;
  out.space = space;
  if (from != space)
    for (MarkupPoint& p : out.points)
      p.position_mm = Eigen::Vector3d(-p.position_mm.x(), -p.position_mm.y(), p.position_mm.z());
  return out;
}

void writeMarkupsJson(const std::string& path, const MarkupSet& set) {
  requireSpace(set, path);
  // Slicer keeps orientations in RAS: the identity reads as diag(-1,-1,1) in LPS.
  const json orientation =
      set.space == "RAS" ? json::array({1, 0, 0, 0, 1, 0, 0, 0, 1}) : json::array({-1, 0, 0, 0, -1, 0, 0, 0, 1});
  json points = json::array();
  for (std::size_t i = 0; i < set.points.size(); ++i) {
    const MarkupPoint& p = set.points[i];
    json cp;
    cp["id"] = std::to_string(i + 1);
    cp["label"] = p.label;
    cp["description"] = p.description;
    cp["associatedNodeID"] = "";
    cp["position"] = json::array({p.position_mm.x(), p.position_mm.y(), p.position_mm.z()});
    cp["orientation"] = orientation;
    cp["selected"] = true;
    cp["locked"] = false;
    cp["visibility"] = true;
    cp["positionStatus"] = "defined";
    points.push_back(cp);
  }
  json node;
  node["type"] = "Fiducial";
  node["coordinateSystem"] = set.space;
  node["coordinateUnits"] = "mm";
  node["locked"] = false;
  node["labelFormat"] = "%N-%d";
  node["controlPoints"] = points;
  json root;
  root["@schema"] =
      "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
      "markups-schema-v1.0.3.json#";
  root["markups"] = json::array({node});
  writeFileAtomic(path, dumpJson(root, 4) + "\n");
}

void writeFcsv(const std::string& path, const MarkupSet& set) {
  requireSpace(set, path);
  std::ostringstream out;
  out.precision(17);  // round trip exact
  out << "# Markups fiducial file version = 4.11\n"
      << "# CoordinateSystem = " << set.space << "\n"
      << "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n";
  for (std::size_t i = 0; i < set.points.size(); ++i) {
    const MarkupPoint& p = set.points[i];
    out << "vtkMRMLMarkupsFiducialNode_" << i << "," << p.position_mm.x() << "," << p.position_mm.y() << ","
        << p.position_mm.z() << ",0,0,0,1,1,1,0," << csvField(p.label) << "," << csvField(p.description) << ",\n";
  }
  writeFileAtomic(path, out.str());
}

}  // namespace pivotal::io
