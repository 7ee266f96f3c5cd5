#pragma once
// Reading a pointer's calibration: the tool.json `pivotal calibrate` writes,
// or a PLUS calibration (`<Transform From="StylusTip" To="Stylus" Matrix=...>`
// anywhere in a PLUS config or results XML).

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace pivotal::io {

/// What the digitizer needs from a calibration.
struct ToolCalibration {
  Eigen::Vector3d tip_offset_mm = Eigen::Vector3d::Zero();  ///< p, the tip in the sensor frame
  /// Covariance of p [mm²]; zero when the file has none (a PLUS XML).
  Eigen::Matrix3d tip_offset_covariance_mm2 = Eigen::Matrix3d::Zero();
  bool has_covariance = false;
  double tip_radius_mm = 0.0;  ///< ball tip radius (0 in a PLUS XML)
  std::string tool;            ///< tool name in the file ("Stylus")
  std::string kind;            ///< "tool.json" or "PLUS XML"
  std::string path;
  std::vector<std::string> warnings;  ///< e.g. a calibration that failed its gates
};

/// Reads `path` as tool.json (by content: a JSON object) or as PLUS XML.
/// `tool` picks the PLUS element when several are present (From/To =
/// `<tool>Tip`/`<tool>`); empty means "the only one". A tool.json with
/// `"solved": false` is refused; `"passed": false` is accepted with a warning.
/// Throws InputError naming the file and the JSON pointer or XML element.
ToolCalibration readToolFile(const std::string& path, const std::string& tool = {});

/// The bytes of a tool file, at most kMaxToolFileBytes (InputError beyond,
/// and for a folder or an unreadable path).
inline constexpr std::size_t kMaxToolFileBytes = std::size_t{16} << 20;
std::string readToolFileText(const std::string& path);

/// The same, from text already in memory (`path` is only used in messages).
ToolCalibration parseToolJson(const std::string& text, const std::string& path);
ToolCalibration parsePlusToolXml(const std::string& text, const std::string& path, const std::string& tool);

}  // namespace pivotal::io
