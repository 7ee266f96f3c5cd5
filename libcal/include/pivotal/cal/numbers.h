#pragma once
// Constants and number formatting shared by every layer of pivotal (libcal is
// the lowest): π once, and the two ways a number is written into messages,
// summaries and reports.

#include <Eigen/Core>
#include <string>

namespace pivotal {

inline constexpr double kPi = 3.14159265358979323846;

/// `v` with `digits` digits after the point, as printf's "%.*f":
/// fixed(0.46919, 3) == "0.469", fixed(12.0, 1) == "12.0".
std::string fixed(double v, int digits);
/// The three components, each fixed(c, digits), joined by `separator`:
/// fixed({1, 2, 3}, 1, ", ") == "1.0, 2.0, 3.0".
std::string fixed(const Eigen::Vector3d& v, int digits, const char* separator = " ");
/// `v` with `digits` significant digits, as an ostream prints it (printf's
/// "%g"): significant(0.046919, 3) == "0.0469", significant(1234.5, 3) == "1.23e+03".
std::string significant(double v, int digits);

}  // namespace pivotal
