#pragma once
// Landmark files for registration, each converted to the side's one space:
// model landmarks to the model space (LPS: the numbers of a mesh file as
// written, which 3D Slicer reads as LPS), digitized landmarks to tracker-side
// numbers (what Slicer shows unchanged in RAS, DESIGN.md).

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace pivotal::io {

struct LabeledPoint {
  std::string label;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  /// 1σ as RMS 3D error [mm] when the file says (pivotal's landmark JSON), else NaN.
  double uncertainty_mm = std::numeric_limits<double>::quiet_NaN();
  /// The part of it shared by all landmarks (tip offset) [mm], else NaN.
  double systematic_uncertainty_mm = std::numeric_limits<double>::quiet_NaN();
};

enum class LandmarkSide {
  kModel,      ///< declared RAS flipped to LPS; no declared space (JSON, CSV): as written
  kDigitized,  ///< declared LPS flipped to RAS (tracker-side numbers); no declared space: as written
};

struct LandmarkFile {
  std::vector<LabeledPoint> points;  ///< in the side's space
  std::string declared_space;        ///< "RAS", "LPS" or "" as the file says
  std::string frame;                 ///< pivotal's landmark JSON: "tracker" or the reference's name
};

/// `.mrk.json`, `.fcsv`, pivotal's landmark `.json` (what `pivotal digitize`
/// writes) or `.csv` label,x,y,z (header row allowed). Throws io::InputError
/// naming the file and line or JSON pointer.
LandmarkFile readLandmarkFile(const std::string& path, LandmarkSide side = LandmarkSide::kModel);

}  // namespace pivotal::io
