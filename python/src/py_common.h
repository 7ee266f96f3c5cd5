#pragma once
// What the Python module's translation units share: NumPy conversions and
// settings from keyword arguments. Settings go through the run config's own
// field lists (batch/src/config_fields.h), so a keyword has the config's name
// (the CLI option's, with underscores), its unit and its range check, and an
// unknown or mistyped keyword is named with the closest known one.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "config_fields.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/cal/settings_check.h"

namespace pivotal::python {

namespace py = pybind11;
namespace config = pipeline::config;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// Keyword arguments as one settings object of the run config: read with the
/// config's readers (reader()), then finish() raises ValueError naming every
/// keyword that is unknown, of the wrong type or out of range.
class Keywords {
 public:
  Keywords(const py::kwargs& kwargs, std::string function);
  config::Reader& reader() { return reader_; }
  /// The keyword's value, if given (marked known).
  const config::json* get(const std::string& key) { return reader_.child(key); }
  /// Adds the problems of a settings struct's check().
  void check(const cal::SettingProblems& problems);
  void finish();

 private:
  std::string function_;
  config::json json_;
  config::Issues issues_;
  config::Reader reader_;
  cal::SettingProblems problems_;
};

/// (N, 3) array of points; throws ValueError naming `what` for any other shape.
std::vector<Eigen::Vector3d> points(const py::handle& array, const char* what);
/// (N, 4, 4) array of homogeneous poses.
std::vector<Eigen::Matrix4d> matrices(const py::handle& array, const char* what);
Eigen::Matrix4d matrix4(const py::handle& array, const char* what);

py::array_t<double> toArray(const std::vector<Eigen::Vector3d>& v);
py::array_t<double> toArray(const std::vector<double>& v);
py::array_t<bool> toBoolArray(const std::vector<char>& v);
py::array_t<double> toArray(const Eigen::MatrixXd& m);
inline py::array_t<double> toArray(const Eigen::Vector3d& v) { return toArray(Eigen::MatrixXd(v)); }
py::array_t<std::uint8_t> toStatusArray(const std::vector<PoseStatus>& v);

/// The pivot result as the Python dict CalibrationResult wraps.
py::dict pivotResult(const cal::PivotResult& r);

void bindCalibrate(py::module_& m);
void bindRecordings(py::module_& m);
void bindRegister(py::module_& m);

}  // namespace pivotal::python
