#pragma once
// Labelled points in the files 3D Slicer reads and writes (FORMATS.md, "3D
// Slicer markups") and in pivotal's own landmark JSON, for the digitizing
// stage to write and the registration stage to read.

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace pivotal::io {

struct MarkupPoint {
  std::string label;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  std::string description;
  /// pivotal's landmark JSON only (`uncertainty_mm`, `systematic_uncertainty_mm`), else NaN.
  double uncertainty_mm = std::numeric_limits<double>::quiet_NaN();
  double systematic_uncertainty_mm = std::numeric_limits<double>::quiet_NaN();
};

struct MarkupSet {
  std::vector<MarkupPoint> points;
  /// "RAS" or "LPS" as a Slicer file declares it (converted to one space when
  /// a .mrk.json mixes them); "" for pivotal's landmark JSON, whose numbers
  /// are tracker-side numbers as the tracker gives them.
  std::string space;
  /// pivotal's landmark JSON: "tracker" or the reference's name; else "".
  std::string frame;
};

/// The same points in `space` ("RAS" or "LPS"): RAS ↔ LPS flips x and y.
/// A set with no declared space is taken as RAS, as Slicer shows tracker numbers.
MarkupSet inSpace(const MarkupSet& set, const std::string& space);

/// `.mrk.json` (schema v1.0.3, one Fiducial node) in set.space (RAS or LPS), atomically.
void writeMarkupsJson(const std::string& path, const MarkupSet& set);
/// `.fcsv` in the v4.11 layout, `# CoordinateSystem = ` set.space, atomically.
void writeFcsv(const std::string& path, const MarkupSet& set);

/// Reads `.mrk.json`, `.fcsv` (v4.11 columns or Slicer 3's label,x,y,z,sel,vis;
/// CoordinateSystem 0/1/RAS/LPS, absent = RAS), pivotal's landmark `.json` or
/// a `.csv` of label,x,y,z (a header row naming label|name, x, y, z allowed;
/// no declared space), by extension. Throws InputError naming the file and line or JSON pointer.
MarkupSet readMarkups(const std::string& path);

}  // namespace pivotal::io
