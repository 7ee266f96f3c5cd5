// The Python module pivotal._pivotal: exceptions, conversions and the
// keyword reader shared by the bindings (py_calibrate.cpp, py_recordings.cpp,
// py_register.cpp). python/pivotal/__init__.py is the package around it.
#include <pybind11/pybind11.h>

#include <stdexcept>

#include "pivotal/io/error.h"
#include "pivotal/io/version.h"
#include "pivotal/register/landmark_registration.h"
#include "py_common.h"

namespace pivotal::python {

namespace {
config::json fromKwargs(const py::kwargs& kwargs) {
  // Python's own json module turns the keywords into JSON text (numbers,
  // strings, lists, dicts, None), which the config reader then reads.
  const py::object dumps = py::module_::import("json").attr("dumps");
  try {
    return config::json::parse(dumps(kwargs).cast<std::string>());
  } catch (const py::error_already_set& e) {
    throw py::value_error(std::string("keyword arguments: ") + e.what());
  }
}
}  // namespace

Keywords::Keywords(const py::kwargs& kwargs, std::string function)
    : function_(std::move(function)), json_(fromKwargs(kwargs)), reader_(json_, "", issues_) {}

void Keywords::check(const cal::SettingProblems& problems) {
  problems_.insert(problems_.end(), problems.begin(), problems.end());
}

void Keywords::finish() {
  reader_.finish();
  std::string all;
  for (const pipeline::ConfigIssue& i : issues_.list) {
    // "/surface/trim_fraction" is the keyword surface={"trim_fraction": ...}.
    std::string key = i.pointer.empty() ? std::string("keywords") : i.pointer.substr(1);
    all += (all.empty() ? "" : "; ") + key + ": " + i.message;
  }
  for (const cal::SettingProblem& p : problems_) all += (all.empty() ? "" : "; ") + p.field + ": " + p.rule;
  if (!all.empty()) throw py::value_error(function_ + ": " + all);
}

std::vector<Eigen::Vector3d> points(const py::handle& array, const char* what) {
  const Array a = Array::ensure(array);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(std::string(what) + ": expected an (N, 3) array of numbers");
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(a.shape(0)));
  const auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) out[static_cast<std::size_t>(i)] = {r(i, 0), r(i, 1), r(i, 2)};
  return out;
}

std::vector<Eigen::Matrix4d> matrices(const py::handle& array, const char* what) {
  const Array a = Array::ensure(array);
  if (!a || a.ndim() != 3 || a.shape(1) != 4 || a.shape(2) != 4)
    throw py::value_error(std::string(what) + ": expected an (N, 4, 4) array of homogeneous poses");
  std::vector<Eigen::Matrix4d> out(static_cast<std::size_t>(a.shape(0)));
  const auto r = a.unchecked<3>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 4; ++col) out[static_cast<std::size_t>(i)](row, col) = r(i, row, col);
  return out;
}

Eigen::Matrix4d matrix4(const py::handle& array, const char* what) {
  const Array a = Array::ensure(array);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw py::value_error(std::string(what) + ": expected a 4x4 matrix");
  Eigen::Matrix4d m;
  const auto r = a.unchecked<2>();
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4; ++col) m(row, col) = r(row, col);
  return m;
}

py::array_t<double> toArray(const std::vector<Eigen::Vector3d>& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) w(static_cast<py::ssize_t>(i), k) = v[i][k];
  return a;
}

py::array_t<double> toArray(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array_t<bool> toBoolArray(const std::vector<char>& v) {
  py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
  bool* d = a.mutable_data();
  for (std::size_t i = 0; i < v.size(); ++i) d[i] = v[i] != 0;
  return a;
}

py::array_t<double> toArray(const Eigen::MatrixXd& m) {
  if (m.cols() == 1) {
    py::array_t<double> a(static_cast<py::ssize_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) a.mutable_data()[i] = m(i, 0);
    return a;
  }
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) w(r, c) = m(r, c);
  return a;
}

py::array_t<std::uint8_t> toStatusArray(const std::vector<PoseStatus>& v) {
  py::array_t<std::uint8_t> a(static_cast<py::ssize_t>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) a.mutable_data()[i] = static_cast<std::uint8_t>(v[i]);
  return a;
}

}  // namespace pivotal::python

PYBIND11_MODULE(_pivotal, m) {
  namespace py = pybind11;
  using namespace pivotal;
  m.doc() = "pivotal's libraries from Python: calibration, recordings, tip points and registration.";
  m.attr("__version__") = pivotal::version();
  // Bad input (a file that cannot be read, a setting out of range in a file)
  // carries the CLI's message: the file, the line or the JSON pointer.
  py::register_exception<io::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<pipeline::RegistrationRefused>(m, "RegistrationRefused", PyExc_RuntimeError);
  py::list names;
  for (int s = 0; s <= static_cast<int>(PoseStatus::kRepeated); ++s) names.append(toString(static_cast<PoseStatus>(s)));
  m.attr("POSE_STATUS") = names;
  python::bindCalibrate(m);
  python::bindRecordings(m);
  python::bindRegister(m);
}
